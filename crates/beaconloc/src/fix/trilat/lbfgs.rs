//! L-BFGS through `argmin` (the thesis used scipy's L-BFGS, section 4.2).

use super::{inverse, Model, NoFix, TrilatConfig};
use crate::Point2;
use argmin::core::{CostFunction, Executor, Gradient, State, TerminationReason};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use std::cell::Cell;

/// History length: the problem has 2 unknowns, so 2 pairs already span the
/// curvature; a few more help when the cost is far from quadratic.
const HISTORY: usize = 5;

/// Cost and gradient evaluations allowed per L-BFGS iteration (More-Thuente
/// needs a handful; MINPACK's default limit is 20).
const EVALS_PER_ITERATION: usize = 40;

/// Relative width of the line search's bracket below which it stops.
/// argmin's default (machine epsilon) lets it cycle without end on some
/// inputs, because the line search's executor has no iteration limit
/// (argmin issue #497); 1e-10 of the step is far finer than `tolerance_m`.
const LINE_SEARCH_WIDTH_TOL: f64 = 1e-10;

/// The change of variables `p = p0 + U^-1 z` with `H0 = U^T U` (Cholesky of
/// `J^T W J` at the start): in `z` the Gauss-Newton Hessian of `C / 2` is
/// the identity, so L-BFGS's first step (a unit gradient step, as it has no
/// curvature history yet) is the Gauss-Newton step instead of a jump of
/// `|grad C|` metres that can land in another basin of the cost.
#[derive(Debug, Clone, Copy)]
struct Whitening {
    p0: Point2,
    /// `U = [[a, b], [0, c]]`.
    a: f64,
    b: f64,
    c: f64,
}

impl Whitening {
    fn new(p0: Point2, hxx: f64, hxy: f64, hyy: f64) -> Option<Self> {
        let a = hxx.sqrt();
        let b = hxy / a;
        let c = (hyy - b * b).sqrt();
        (a > 0.0 && c > 0.0 && a.is_finite() && b.is_finite() && c.is_finite()).then_some(Self { p0, a, b, c })
    }
    /// `p = p0 + U^-1 z`.
    fn point(&self, z: &[f64]) -> Point2 {
        let zy = z[1] / self.c;
        Point2::new(self.p0.x + (z[0] - self.b * zy) / self.a, self.p0.y + zy)
    }
    /// `grad_z = U^-T grad_p`.
    fn gradient(&self, gx: f64, gy: f64) -> Vec<f64> {
        let zx = gx / self.a;
        vec![zx, (gy - self.b * zx) / self.c]
    }
}

/// The cost `C(p) / 2 = sum w f^2 / 2` and its gradient (`J^T W f` in `p`)
/// in whitened coordinates for argmin, with an evaluation budget: past it
/// every call fails, which ends the line search and with it the solve, so
/// the solve always terminates. It also remembers the lowest-cost point it
/// evaluated, which outlives an argmin error (the executor consumes the
/// problem).
struct RangeProblem<'m, 'o> {
    model: &'m Model<'o>,
    whitening: Whitening,
    evals: &'m Cell<usize>,
    best: &'m Cell<(f64, Point2)>,
    budget: usize,
}

impl RangeProblem<'_, '_> {
    fn spend(&self) -> Result<(), argmin::core::Error> {
        let n = self.evals.get() + 1;
        self.evals.set(n);
        if n > self.budget {
            return Err(argmin::core::Error::msg("trilateration: L-BFGS evaluation budget exhausted"));
        }
        Ok(())
    }
}

impl CostFunction for RangeProblem<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, z: &Self::Param) -> Result<f64, argmin::core::Error> {
        self.spend()?;
        let p = self.whitening.point(z);
        let c = self.model.cost(p);
        if c < self.best.get().0 {
            self.best.set((c, p));
        }
        Ok(0.5 * c)
    }
}

impl Gradient for RangeProblem<'_, '_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, z: &Self::Param) -> Result<Vec<f64>, argmin::core::Error> {
        self.spend()?;
        let ne = self.model.normal(self.whitening.point(z));
        Ok(self.whitening.gradient(ne.gx, ne.gy))
    }
}

/// `(position, iterations, converged)` by L-BFGS from `p0`, in the whitened
/// coordinates of [`Whitening`].
///
/// The gradient tolerance is `sqrt(lambda_min(H0)) tolerance_m`: near the
/// minimum `|grad_z| ~ |z - z*|` and `|p - p*| <= |z - z*| /
/// sqrt(lambda_min(H0))`, so this stops about `tolerance_m` from the minimum
/// whatever the weights' scale. The cost tolerance is zero (the gradient
/// decides). A line search that cannot progress, or an exhausted evaluation
/// budget, ends the solve at the best point so far, which is reported as
/// converged only when the gradient test passes there.
pub(super) fn lbfgs(model: &Model<'_>, p0: Point2, cfg: &TrilatConfig) -> Result<(Point2, usize, bool), NoFix> {
    let ne = model.normal(p0);
    if inverse(&ne).is_none() {
        return Err(NoFix::Diverged);
    }
    let whitening = Whitening::new(p0, ne.hxx, ne.hxy, ne.hyy).ok_or(NoFix::Diverged)?;
    let tr = ne.hxx + ne.hyy;
    let det = ne.hxx * ne.hyy - ne.hxy * ne.hxy;
    let lambda_min = 0.5 * tr - (0.25 * tr * tr - det).max(0.0).sqrt();
    let tol_grad = lambda_min.sqrt() * cfg.tolerance_m;
    if !(tol_grad.is_finite() && tol_grad > 0.0) {
        return Err(NoFix::Diverged);
    }
    let linesearch =
        MoreThuenteLineSearch::new().with_width_tolerance(LINE_SEARCH_WIDTH_TOL).map_err(|_| NoFix::Diverged)?;
    let solver = LBFGS::new(linesearch, HISTORY)
        .with_tolerance_grad(tol_grad)
        .and_then(|s| s.with_tolerance_cost(0.0))
        .map_err(|_| NoFix::Diverged)?;
    let budget = EVALS_PER_ITERATION.saturating_mul(cfg.max_iterations.saturating_add(1));
    let (evals, best) = (Cell::new(0), Cell::new((ne.cost, p0)));
    let problem = RangeProblem { model, whitening, evals: &evals, best: &best, budget };
    let result = Executor::new(problem, solver)
        .configure(|state| state.param(vec![0.0, 0.0]).max_iters(cfg.max_iterations as u64))
        .run();
    let gradient_ok = |p: Point2| {
        let ne = model.normal(p);
        let g = whitening.gradient(ne.gx, ne.gy);
        g[0].hypot(g[1]) <= tol_grad
    };
    match result {
        Ok(result) => {
            let state = result.state();
            let iterations = usize::try_from(state.get_iter()).unwrap_or(usize::MAX);
            let z = state.get_best_param().or(state.get_param()).ok_or(NoFix::Diverged)?;
            let p = whitening.point(z);
            let converged = match state.get_termination_reason() {
                Some(TerminationReason::SolverConverged) => true,
                Some(TerminationReason::MaxItersReached) => false,
                _ => gradient_ok(p),
            };
            Ok((p, iterations, converged))
        }
        // Only the evaluation budget fails outside a line search; the
        // iteration count is then unknown, so report the limit.
        Err(_) => {
            let p = best.get().1;
            Ok((p, cfg.max_iterations, gradient_ok(p)))
        }
    }
}
