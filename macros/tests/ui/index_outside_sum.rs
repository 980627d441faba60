use rigidity_macros::constraint;

#[constraint]
fn bad(p: Polygon) -> f64 {
    norm(p[k])
}

fn main() {}
