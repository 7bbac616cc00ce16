//! Listing a module's parameters (names, ids, shapes), for reports and checks.

use burn::module::{Module, ModuleVisitor, Param, ParamId};
use burn::prelude::*;

/// One parameter tensor of a module.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamEntry {
    /// Dotted path in the module tree (as in the burnpack record), e.g. `lstm.hh.weight`.
    pub path: String,
    /// The id shared by clones and forks (and by gradients).
    pub id: ParamId,
    /// Its shape.
    pub shape: Vec<usize>,
    /// Whether it requires a gradient (false on a device without autodiff, and for the
    /// frozen GloVe node vectors of the graph models).
    pub requires_grad: bool,
}

impl ParamEntry {
    /// Number of values.
    pub fn numel(&self) -> usize {
        self.shape.iter().product()
    }
}

#[derive(Default)]
struct Lister {
    path: Vec<String>,
    out: Vec<ParamEntry>,
}

impl ModuleVisitor for Lister {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_owned());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let value = param.val();
        self.out.push(ParamEntry {
            path: self.path.join("."),
            id: param.id,
            shape: value.dims().to_vec(),
            requires_grad: value.is_require_grad(),
        });
    }
}

/// Whether every value of every float parameter of `module` is finite (no NaN, no infinity):
/// a diverged model fails it.
pub fn all_finite<M: Module>(module: &M) -> bool {
    struct Finite(bool);
    impl ModuleVisitor for Finite {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if self.0 {
                self.0 = crate::to_vec(param.val()).iter().all(|x| x.is_finite());
            }
        }
    }
    let mut v = Finite(true);
    module.visit(&mut v);
    v.0
}

/// Every float parameter of `module`, in visiting order.
pub fn parameters<M: Module>(module: &M) -> Vec<ParamEntry> {
    let mut v = Lister::default();
    module.visit(&mut v);
    v.out
}

#[cfg(test)]
mod tests {
    use burn::nn::LinearConfig;

    use super::*;

    #[test]
    fn one_non_finite_value_anywhere_fails_all_finite() {
        let dev = Device::flex();
        let mut l = LinearConfig::new(2, 2).init(&dev);
        assert!(all_finite(&l));
        assert_eq!(parameters(&l).len(), 2);
        l.bias = Some(Param::from_tensor(Tensor::from_data(
            [0.0f32, f32::NAN],
            &dev,
        )));
        assert!(!all_finite(&l));
        l.bias = Some(Param::from_tensor(Tensor::from_data(
            [0.0f32, f32::INFINITY],
            &dev,
        )));
        assert!(!all_finite(&l));
    }
}
