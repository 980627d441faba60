//! Checks shared by the modules: two systems' derivatives side by side, and finite differences.

use rigidity_core::system::fd::{check_constraints, FdOptions};
use rigidity_core::{Order, System};

/// Every value, local gradient and local Hessian of two systems of one layout, to `tol` relative
/// to the largest entry of each constraint's output in `b`.
pub fn agree(a: &System, b: &System, tol: f64, what: &str) {
    for order in [Order::Value, Order::Gradient, Order::Hessian] {
        let (ea, eb) = (a.evaluate(order).unwrap(), b.evaluate(order).unwrap());
        for r in 0..a.n_constraints() {
            let mut sa = vec![ea.values()[r]];
            let mut sb = vec![eb.values()[r]];
            if order >= Order::Gradient {
                sa.extend_from_slice(ea.local_gradient(r));
                sb.extend_from_slice(eb.local_gradient(r));
            }
            if order >= Order::Hessian {
                sa.extend_from_slice(ea.local_hessian(r));
                sb.extend_from_slice(eb.local_hessian(r));
            }
            let scale = sb.iter().fold(1e-300f64, |m, x| m.max(x.abs()));
            for (k, (x, y)) in sa.iter().zip(&sb).enumerate() {
                assert!(
                    (x - y).abs() <= tol * scale,
                    "{what}, {order:?}, row {r}, entry {k}: {x} vs {y}"
                );
            }
        }
    }
}

/// Every constraint's derivatives against finite differences.
pub fn fd_ok(system: &System, what: &str) {
    let r = check_constraints(system, &FdOptions::default()).unwrap();
    assert!(r.worst_error() < 1e-7, "{what}: {r}");
}
