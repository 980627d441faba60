use rigidity_macros::constraint;

#[constraint]
fn bad(x: f64) -> f64 {
    cosh(x)
}

fn main() {}
