use rigidity_macros::constraint;

#[constraint]
fn bad(p: Polygon) -> f64 {
    sum(k, sum(j, cross(p[k], p[k + 1])))
}

fn main() {}
