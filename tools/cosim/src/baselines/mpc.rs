//! `mpc` (and `mpc-dob`): constrained linear MPC on the linearised pole, Clarabel every period.

use super::error_and_feedforward;
use super::law::*;
use crate::baselines::linear::{dare, Discrete, PoleLinearisation, Weights};
use anyhow::Context;
use anyhow::{bail, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::{DMatrix, DVector, RowVector2, Vector2};

/// Prediction settings of the `mpc` baseline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcSettings {
    /// Prediction horizon in s (rounded to whole communication steps).
    pub horizon: f64,
    /// Stage weights (the terminal weight is the DARE solution for them).
    pub weights: Weights,
}

impl Default for MpcSettings {
    /// A 0.5 s horizon, twice the unstable time constant `1/sqrt(a)` of the default model
    /// (0.25 s), with the LQR's weights.
    fn default() -> Self {
        Self {
            horizon: 0.5,
            weights: Weights::default(),
        }
    }
}

/// How the last [`Mpc::solve`] found its move.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MpcPath {
    /// The LQR's predicted forces lie within the bound at every checked step: the QP's
    /// minimiser is `c = 0` and the move is the LQR's, with no solve.
    Unconstrained,
    /// Clarabel solved the QP.
    Solved,
    /// The QP was infeasible (the state cannot be held within the bound over the horizon): the
    /// move is the LQR's, clipped.
    Infeasible,
}

/// The solution of one MPC problem.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcSolution {
    /// The perturbations `c_j` of the LQR move in each block, in N.
    pub c: Vec<f64>,
    /// The first move `v_0 = -K z0 + c_0` in N (the force is `u_ff + v_0`).
    pub first_move: f64,
    /// How it was found.
    pub path: MpcPath,
}

/// `mpc`: constrained linear MPC on the discretised linearisation, predicted at the
/// communication step; `mpc-dob` is offset-free: its prediction model carries `d-hat`.
///
/// The prediction runs at the communication step `h` over the horizon `N h` (0.5 s: 500 steps at
/// 1 ms) in the closed-loop form of dual-mode MPC (J. A. Rossiter, *Model-Based Predictive
/// Control*, 2003, ch. 6): the moves are the LQR's plus a perturbation,
/// `v_k = -K z_k + c_k`, with `K` and `P` the DARE solution at `h` for the LQR's weights, and the
/// perturbations blocked (held over blocks of 1, 2, 4, ... steps: nine variables at 1 ms). For
/// this form the cost `sum_{k<N} (z_k' Q z_k + r v_k^2) + z_N' P z_N` equals
/// `z0' P z0 + (r + Bd' P Bd) sum_k c_k^2` exactly, so the QP is
///
/// ```text
/// min  sum_j L_j c_j^2   s.t.  u_min - u_ff <= v_k <= u_max - u_ff  at the checked steps k,
/// ```
///
/// (`L_j` the block lengths), with the bound checked at every one of the first 20 predicted steps
/// and at every tenth step after (every step at 1 ms would be 1,000 rows). With the bound inactive
/// the minimiser is `c = 0` and the first move is the LQR's to the last bit, whatever the horizon
/// or the blocking; the applied force `u_ff + v_0` is always one of the QP's constraints.
/// `u_ff` (and with it the reference) is held over the horizon. The disturbance enters `x2'`
/// where the force does, so the offset-free prediction `z' = F z + G (v + d-hat / b)` is the same
/// problem with `u_ff` shifted by `-d-hat / b`.
///
/// Clarabel because it is pure Rust (nothing to build besides the crate, no BLAS or C toolchain),
/// permissively licensed, and an interior-point method that returns the solution to 1e-8
/// accuracy, so the bound holds to solver precision. Its KKT structure and symbolic factorisation
/// are kept across periods and only `b` is updated in place (`update_b`); the linear term is zero.
pub struct Mpc {
    settings: BaselineSettings,
    lin: PoleLinearisation,
    prediction: Discrete,
    gain: RowVector2<f64>,
    blocks: Vec<usize>,
    /// The predicted steps whose force is constrained.
    checked: Vec<usize>,
    /// `v_k = rows[i] z0 + moves[i] c` for the checked step `k = checked[i]`.
    rows: DMatrix<f64>,
    moves: DMatrix<f64>,
    solver: DefaultSolver<f64>,
    b: Vec<f64>,
    dob: Option<Dob>,
    /// Periods solved by Clarabel.
    pub solves: u64,
    /// Interior-point iterations over all solves.
    pub iterations: u64,
    /// Periods whose LQR prediction stayed within the bound (no solve).
    pub unconstrained: u64,
    /// Periods with an infeasible QP (the clipped LQR move applied).
    pub infeasible: u64,
}

/// The block lengths for a horizon of `n` steps: 1, 2, 4, ... with the last one cut to fit.
pub fn move_blocks(n: usize) -> Vec<usize> {
    let mut blocks = Vec::new();
    let (mut len, mut total) = (1, 0);
    while total < n {
        let l = len.min(n - total);
        blocks.push(l);
        total += l;
        len *= 2;
    }
    blocks
}

impl Mpc {
    /// The MPC for the controller's model and bounds in `settings` at the communication step
    /// `h` (s), with the disturbance observer if `with_dob`.
    pub fn new(
        settings: BaselineSettings,
        mpc: MpcSettings,
        h: f64,
        with_dob: bool,
    ) -> Result<Self> {
        let lin = PoleLinearisation::of(&settings.model);
        let d = lin.discretise(h);
        let (p, k) = dare(&d, &mpc.weights);
        let n = ((mpc.horizon / h).round() as usize).max(1);
        let blocks = move_blocks(n);
        let block_of: Vec<usize> = blocks
            .iter()
            .enumerate()
            .flat_map(|(j, &l)| std::iter::repeat_n(j, l))
            .collect();
        let checked: Vec<usize> = (0..n).filter(|&k| k < 20 || k % 10 == 0).collect();
        let nb = blocks.len();
        let closed = d.ad - d.bd * k;
        // z_k = Sx_k z0 + Su_k c, v_k = -K z_k + c_{b(k)}.
        let mut rows = DMatrix::zeros(checked.len(), 2);
        let mut moves = DMatrix::zeros(checked.len(), nb);
        let mut sx = nalgebra::Matrix2::identity();
        let mut su = DMatrix::<f64>::zeros(2, nb);
        let mut next = 0;
        for step in 0..n {
            if checked.get(next) == Some(&step) {
                let r = -k * sx;
                rows.set_row(next, &DMatrix::from_row_slice(1, 2, r.as_slice()).row(0));
                let mut m = -(DMatrix::from_row_slice(1, 2, k.as_slice()) * &su);
                m[(0, block_of[step])] += 1.0;
                moves.set_row(next, &m.row(0));
                next += 1;
            }
            sx = closed * sx;
            let closed_d = DMatrix::from_column_slice(2, 2, closed.as_slice());
            let mut su_next = closed_d * &su;
            su_next[(0, block_of[step])] += d.bd[0];
            su_next[(1, block_of[step])] += d.bd[1];
            su = su_next;
        }
        let weight = mpc.weights.r + (d.bd.transpose() * p * d.bd)[0];
        // 1/2 c' P c with P = diag(2 L_j (r + Bd' P Bd)).
        let hess = CscMatrix::new(
            nb,
            nb,
            (0..=nb).collect(),
            (0..nb).collect(),
            blocks.iter().map(|&l| 2.0 * l as f64 * weight).collect(),
        );
        let m = checked.len();
        // [M; -M] c <= [u_max - u_ff - R z0; R z0 - (u_min - u_ff)].
        let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
        for j in 0..nb {
            for i in 0..m {
                if moves[(i, j)] != 0.0 {
                    rowval.push(i);
                    nzval.push(moves[(i, j)]);
                }
            }
            for i in 0..m {
                if moves[(i, j)] != 0.0 {
                    rowval.push(m + i);
                    nzval.push(-moves[(i, j)]);
                }
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(2 * m, nb, colptr, rowval, nzval);
        let b: Vec<f64> = (0..2 * m)
            .map(|i| {
                if i < m {
                    settings.u_max
                } else {
                    -settings.u_min
                }
            })
            .collect();
        let clarabel_settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .build()
            .map_err(|e| anyhow::anyhow!("Clarabel settings: {e:?}"))?;
        let solver = DefaultSolver::new(
            &hess,
            &vec![0.0; nb],
            &a,
            &b,
            &[NonnegativeConeT(2 * m)],
            clarabel_settings,
        )
        .map_err(|e| anyhow::anyhow!("Clarabel set-up: {e:?}"))?;
        Ok(Self {
            settings,
            lin,
            prediction: d,
            gain: k,
            blocks,
            checked,
            rows,
            moves,
            solver,
            b,
            dob: settings.observer(with_dob),
            solves: 0,
            iterations: 0,
            unconstrained: 0,
            infeasible: 0,
        })
    }

    /// The prediction model (at the communication step).
    pub fn prediction(&self) -> &Discrete {
        &self.prediction
    }

    /// The LQR gain `K` the moves perturb (N/rad, N s/rad).
    pub fn gain(&self) -> RowVector2<f64> {
        self.gain
    }

    /// The block lengths of the perturbations, in steps.
    pub fn blocks(&self) -> &[usize] {
        &self.blocks
    }

    /// The predicted steps whose force is constrained.
    pub fn checked_steps(&self) -> &[usize] {
        &self.checked
    }

    /// Solves the problem for error `z0` and feedforward `u_ff` (N).
    pub fn solve(&mut self, z0: Vector2<f64>, u_ff: f64) -> Result<MpcSolution> {
        let m = self.checked.len();
        let free = &self.rows * DVector::from_column_slice(z0.as_slice());
        let lqr_move = free[0];
        for i in 0..m {
            self.b[i] = self.settings.u_max - u_ff - free[i];
            self.b[m + i] = free[i] - (self.settings.u_min - u_ff);
        }
        let nb = self.blocks.len();
        if self.b.iter().all(|&v| v >= 0.0) {
            self.unconstrained += 1;
            return Ok(MpcSolution {
                c: vec![0.0; nb],
                first_move: lqr_move,
                path: MpcPath::Unconstrained,
            });
        }
        self.solver
            .update_b(&self.b)
            .map_err(|e| anyhow::anyhow!("Clarabel update_b: {e:?}"))?;
        self.solver.solve();
        self.iterations += u64::from(self.solver.info.iterations);
        match self.solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                self.solves += 1;
                let c = self.solver.solution.x.clone();
                let first_move = lqr_move + (self.moves.row(0) * DVector::from_column_slice(&c))[0];
                Ok(MpcSolution {
                    c,
                    first_move,
                    path: MpcPath::Solved,
                })
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                self.infeasible += 1;
                let first_move =
                    (u_ff + lqr_move).clamp(self.settings.u_min, self.settings.u_max) - u_ff;
                Ok(MpcSolution {
                    c: vec![0.0; nb],
                    first_move,
                    path: MpcPath::Infeasible,
                })
            }
            s => bail!("mpc: Clarabel returned {s:?}"),
        }
    }
}

impl ControlLaw for Mpc {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let (z, u_ff) = error_and_feedforward(&self.lin, m, Dob::d_hat(&self.dob));
        let solution = self
            .solve(z, u_ff)
            .with_context(|| format!("at t = {} s", m.t))?;
        let raw = u_ff + solution.first_move;
        let u = self.settings.clip(raw);
        Dob::record(&mut self.dob, m, u);
        Ok(Command { u, u_raw: raw })
    }
    fn advance(&mut self, _t: f64, h: f64) -> Result<()> {
        Dob::advance(&mut self.dob, h);
        Ok(())
    }
}
