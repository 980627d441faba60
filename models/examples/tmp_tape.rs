use rigidity_core::constraint::dsl::LocalKernel;
use rigidity_core::constraint::tape::Kernel;
use rigidity_models::model::constraints::{CellArea, CellPerimeter};
fn main() {
    for src in [CellArea::SOURCE, CellPerimeter::SOURCE] {
        let k = Kernel::compile_one(src).unwrap();
        let t = k.tape();
        let o = &t.outer;
        println!(
            "outer: code {} (value {}, grad {}), grad {}, hess {}",
            o.code.len(),
            o.value_end,
            o.gradient_end,
            o.gradient.len(),
            o.hessian.len()
        );
        for w in &t.sums {
            let consts = w.code.iter().filter(|i| format!("{i:?}").starts_with("Const")).count();
            let loads = w
                .code
                .iter()
                .filter(|i| {
                    let d = format!("{i:?}");
                    d.starts_with("Var") || d.starts_with("Param")
                })
                .count();
            println!("sum: code {} (value {}, grad {}), consts {consts}, loads {loads}, vars {}, grad {}, hess {}", w.code.len(), w.value_end, w.gradient_end, w.vars.len(), w.gradient.len(), w.hessian.len());
            println!("{:?}", w.code);
        }
    }
}
