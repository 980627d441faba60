use rigidity_macros::constraint;

#[constraint]
fn bad(xi: Point, #[param] l0: f64) -> f64 {
    norm(l0)
}

fn main() {}
