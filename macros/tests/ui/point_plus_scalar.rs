use rigidity_macros::constraint;

#[constraint]
fn bad(xi: Point, xj: Point) -> f64 {
    norm(xj - xi + 1.0)
}

fn main() {}
