use rigidity_macros::constraint;

#[constraint]
fn bad(x: f64, #[param] n: f64) -> f64 {
    powi(x, n)
}

fn main() {}
