//! Levenberg-Marquardt on small problems whose residuals are given by a
//! closure, with a central-difference Jacobian (the symmetry plane and the
//! line-gradient alignment: three parameters, a few dozen residuals).
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{Dyn, OMatrix, OVector, U1, U3, VecStorage, Vector3};

struct Numeric<F> {
    f: F,
    x: Vector3<f64>,
    m: usize,
}

impl<F: Fn(&Vector3<f64>, &mut Vec<f64>)> Numeric<F> {
    fn eval(&self, x: &Vector3<f64>) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.m);
        (self.f)(x, &mut out);
        out
    }
}

impl<F: Fn(&Vector3<f64>, &mut Vec<f64>)> LeastSquaresProblem<f64, Dyn, U3> for Numeric<F> {
    type ResidualStorage = VecStorage<f64, Dyn, U1>;
    type JacobianStorage = VecStorage<f64, Dyn, U3>;
    type ParameterStorage = nalgebra::ArrayStorage<f64, 3, 1>;

    fn set_params(&mut self, x: &Vector3<f64>) {
        self.x = *x;
    }
    fn params(&self) -> Vector3<f64> {
        self.x
    }
    fn residuals(&self) -> Option<OVector<f64, Dyn>> {
        let r = self.eval(&self.x);
        (r.len() == self.m && r.iter().all(|v| v.is_finite()))
            .then(|| OVector::<f64, Dyn>::from_vec(r))
    }
    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U3>> {
        let mut j = OMatrix::<f64, Dyn, U3>::zeros(self.m);
        for k in 0..3 {
            let h = 1e-6 * (1.0 + self.x[k].abs());
            let (mut xp, mut xm) = (self.x, self.x);
            xp[k] += h;
            xm[k] -= h;
            let (rp, rm) = (self.eval(&xp), self.eval(&xm));
            if rp.len() != self.m || rm.len() != self.m {
                return None;
            }
            for i in 0..self.m {
                j[(i, k)] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        j.iter().all(|v| v.is_finite()).then_some(j)
    }
}

/// Minimises `|f(x)|^2` over three parameters from `start`. Returns the
/// minimiser and whether LM reported success; `f` writes its residuals into
/// the vector it is given (always the same count).
pub(crate) fn minimize3(
    start: Vector3<f64>,
    f: impl Fn(&Vector3<f64>, &mut Vec<f64>),
) -> (Vector3<f64>, bool) {
    let mut probe = Vec::new();
    f(&start, &mut probe);
    let problem = Numeric {
        f,
        x: start,
        m: probe.len(),
    };
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(50)
        .minimize(problem);
    let ok = report.termination.was_successful()
        || matches!(
            report.termination,
            levenberg_marquardt::TerminationReason::NoImprovementPossible(_)
        );
    (problem.x, ok)
}

#[cfg(test)]
mod tests {
    #[test]
    fn finds_a_known_minimum() {
        let target = nalgebra::Vector3::new(1.0, -2.0, 0.5);
        let (x, ok) = super::minimize3(nalgebra::Vector3::zeros(), |x, out| {
            out.clear();
            out.extend((x - target).iter().map(|v| v * 3.0));
            out.push((x[0] - 1.0) * (x[1] + 2.0));
        });
        assert!(ok && (x - target).norm() < 1e-8, "{x}");
    }
}
