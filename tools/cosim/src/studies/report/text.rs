//! The prose of `REPORT.md` around the headline: the controllers, the tuning, every scenario,
//! the regions of attraction, the network's lag, the robustness samples, the effort front, the
//! delay sweep, the margins, the network-rate sensitivity, the paper's claims and how to
//! reproduce the run.

use super::citations::{f, result_path, roa_path, stats_path, Cites};
use super::collect::{FRONT_GAINS, MPC_DELAY_LIMIT, ROA_DISTURBANCE};
use super::data::{Data, DelayPoint, LagPoint, TuningPoint};
use super::figures::roa_file;
use super::headline::sample_table;
use crate::baselines::ControllerKind;
use crate::studies::roa::RecoverableSet;
use std::fmt::Write as _;

fn threads() -> usize {
    rayon::current_num_threads()
}

/// `REPORT.md` from `d`, with the headline `headline_md`, the trajectory figures of the scenarios
/// that have one, the stages' wall times in s and the whole run's, `total`, in s.
pub(super) fn write_markdown(
    d: &Data,
    headline_md: &str,
    cites: &mut Cites,
    trajectories: &[(&str, String)],
    timings: &[(&str, f64)],
    total: f64,
) -> String {
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(
        w,
        "# PRNN-ABC against saturated backstepping, the exact QP, LQR and MPC, with and without a disturbance estimate\n"
    );
    let _ = writeln!(
        w,
        "Written by `prnn-cosim report{}` (or `cargo xtask report`) in {total:.0} s on {} threads. Every number below comes from that run: the shipped scenarios (`{}`), the sweep file `{}` and its variants, and the grids written in this section's text. The PRNN-ABC rows run the packaged FMU `{}` through the master's FMI importer; the baselines run in the master.{}\n",
        if d.quick { " --quick" } else { "" },
        threads(),
        d.scenarios.display(),
        d.robustness.display(),
        d.fmu
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        if d.quick {
            " **Quick mode: a few draws per sample and small grids; the figures show that the report works, not what the controllers do.**"
        } else {
            ""
        }
    );
    let _ = writeln!(w, "## Controllers\n");
    let _ = writeln!(
        w,
        "Grouped by what they know. The disturbance estimate of the `-dob` controllers is one component of the controller crate (`prnn_abc::observer::DisturbanceObserver`): the estimate of `rls_mode = 3` with the parameters held at the model (the same random walk, q = 1 1/s, p0 = 100, the same finite-difference acceleration). `prnn-abc-dob` is the FMU with `rls_mode = 4`, which runs that estimate alone. The cost is the wall time of a period of `regulation-0.2` on one thread in this run, with the analytic plant's step (RK4, 4 substeps) and the master included (median of 3).\n"
    );
    let _ = writeln!(
        w,
        "| group | name | law | cost per period / ns |\n|---|---|---|---|"
    );
    for kind in ControllerKind::ALL {
        let law = kind.description();
        let cost = d
            .costs
            .iter()
            .find(|c| c.controller == kind.name())
            .map(|c| format!("{:.0}", c.ns_per_period))
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            w,
            "| {} | `{}` | {law} | {cost} |",
            kind.knowledge().title(),
            kind.name()
        );
    }
    let _ = writeln!(
        w,
        "\nAll controllers use the model the scenario gives the controller (`[controller]` keys) and the same gains c1 = c2 = 5 1/s, T = 1, R = 0.01 unless the scenario says otherwise, and regulate the pole only; the cart is free, as in the paper (ERRATA B.9). With r = 0.01 the LQR has about twice the bandwidth of backstepping with c1 = c2 = 5, so the default tunings are not comparable in effort: see the tuning section. `time_outside_bound` is the time the raw command (before any clipping) lay outside the bound by more than 1 uN; the applied force is always inside. `fell` means |x1| reached pi/2; a fallen run stops there. Settling is the 2 % band of the initial error; `balanced` means |x1 - x1d| <= 0.02 rad from `balance_time` on, within 5 s.\n"
    );

    let _ = writeln!(w, "## Headline\n");
    let _ = writeln!(w, "{headline_md}");

    // Tuning.
    let _ = writeln!(w, "## Settling time against effort\n");
    let _ = writeln!(
        w,
        "`regulation-0.2` (0.2 rad, 10 N, analytic plant) for each controller over its gain: c1 = c2 from 1.5 to 30 1/s for the backstepping family, the LQR's and MPC's force weight r from 1e-4 to 10 1/N^2 (the angle and rate weights fixed). Each controller is then tuned to the settling time of `prnn-abc` at its defaults within 2 % by bisection. Data in `tuning.json`.\n\n![settling time against effort](tuning-pareto.png)\n"
    );
    let _ = writeln!(
        w,
        "Every controller is tuned twice: to `prnn-abc`'s settling time at its defaults ({} s) and to the default `lqr`'s ({} s). The robustness samples run at the defaults and at both.\n",
        f(d.tuning.target_settling_time),
        f(d.tuning.fast_target_settling_time)
    );
    let _ = writeln!(
        w,
        "| controller | gain | at `prnn-abc`'s speed: gain, settling / s, integral u^2 / N^2 s | at the LQR's speed: gain, settling / s, integral u^2 / N^2 s |\n|---|---|---|---|"
    );
    let cell = |m: Option<&TuningPoint>| match m {
        Some(m) => format!(
            "{}, {}, {}",
            f(m.gain),
            f(m.settling_time),
            f(m.integral_u2)
        ),
        None => "not reached in the searched range".into(),
    };
    for kind in ControllerKind::ALL {
        let c = kind.name();
        let _ = writeln!(
            w,
            "| `{c}` | {} | {} | {} |",
            crate::studies::samples::gain_name(kind),
            cell(d.matched(c)),
            cell(d.matched_fast(c))
        );
    }
    let _ = writeln!(w);

    // Scenarios, without repeating a table.
    let _ = writeln!(
        w,
        "## Every shipped scenario, every controller, both plants\n"
    );
    let _ = writeln!(w, "Full rows in `results.json`.\n");
    let mut names: Vec<&str> = d.rows.iter().map(|r| r.scenario.as_str()).collect();
    names.dedup();
    let mut shown: Vec<(&str, Vec<String>)> = Vec::new();
    for name in names {
        let lines: Vec<String> = d
            .rows
            .iter()
            .filter(|r| r.scenario == name)
            .map(|r| {
                format!(
                    "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} |",
                    r.controller,
                    r.plant,
                    if r.fell { "**yes**" } else { "no" },
                    f(r.settling_time),
                    f(r.overshoot_percent),
                    f(r.max_abs_u),
                    f(r.time_outside_bound),
                    f(r.rms_error_after_5s),
                    f(r.integral_u2)
                )
            })
            .collect();
        let _ = writeln!(w, "### {name}\n");
        if let Some((same, _)) = shown.iter().find(|(_, l)| *l == lines) {
            let _ = writeln!(
                w,
                "Every row equals `{same}`'s: the two scenarios differ only in settings that leave these runs as they are (`rls_mode`, which every controller here sets itself; `force_source = input`, whose measured force is the command in this loop).\n"
            );
            continue;
        }
        let _ = writeln!(
            w,
            "| controller | plant | fell | settling / s | overshoot / % | max abs u / N | raw outside bound / s | RMS error after 5 s / rad | integral u^2 / N^2 s |\n|---|---|---|---|---|---|---|---|---|"
        );
        for l in &lines {
            let _ = writeln!(w, "{l}");
        }
        if let Some((_, file)) = trajectories.iter().find(|(n, _)| *n == name) {
            let _ = writeln!(w, "\n![every controller on {name}, analytic plant]({file})");
        }
        let _ = writeln!(w);
        shown.push((name, lines));
    }

    // Regions of attraction.
    let n = d.maps.first().map(|m| m.x1.len()).unwrap_or(0);
    let set = RecoverableSet::new(&prnn_abc::ModelParams::default(), 10.0, 0.0);
    let _ = writeln!(w, "## Regions of attraction at a 10 N bound\n");
    let _ = writeln!(
        w,
        "Grid of {n} x {n} initial states, x1(0) from -1.2 to 1.2 rad and x2(0) from -4 to 4 rad/s, analytic plant, 6 s runs; a point counts if the pole is balanced within 5 s. No controller can bring the pole back from outside the recoverable set: the strip between the stable manifolds of the saturated equilibria at x1 = {:.3} and {:.3} rad (|x2| < {:.2} rad/s at x1 = 0; see `prnn_cosim::studies::roa`), drawn on every map. Each controller's region is given as its share of that set's cells, for the exact model, a model error of -50 % and +50 % (m_c, m, l of the controller scaled together) and a constant disturbance of {ROA_DISTURBANCE} rad/s^2 (which moves the set). Data in `roa.json`.\n",
        set.equilibria.0,
        set.equilibria.1,
        set.upper_at(0.0)
    );
    let _ = writeln!(
        w,
        "| controller | exact model | model error -50 % | model error +50 % | d = {ROA_DISTURBANCE} rad/s^2 | balanced outside the set (all four) |\n|---|---|---|---|---|---|"
    );
    for kind in ControllerKind::ALL {
        let c = kind.name();
        let cell = |e: f64, dd: f64| {
            d.map(c, e, dd)
                .map(|m| format!("[{:.1} %]({})", 100.0 * m.share_of_recoverable, roa_file(m)))
                .unwrap_or_else(|| "-".into())
        };
        let outside: usize = d
            .maps
            .iter()
            .filter(|m| m.controller == c)
            .map(|m| m.balanced_outside)
            .sum();
        let _ = writeln!(
            w,
            "| `{c}` | {} | {} | {} | {} | {outside} |",
            cell(0.0, 0.0),
            cell(-0.5, 0.0),
            cell(0.5, 0.0),
            cell(0.0, ROA_DISTURBANCE)
        );
    }
    let _ = writeln!(w);
    for c in ["prnn-abc", "lqr", "mpc-dob"] {
        if let Some(m) = d.map(c, 0.0, ROA_DISTURBANCE) {
            let _ = writeln!(
                w,
                "![region of attraction of {c} under a constant disturbance]({})",
                roa_file(m)
            );
        }
    }
    let _ = writeln!(w);

    // Lag.
    let _ = writeln!(w, "## The cost of the network's lag\n");
    let _ = writeln!(
        w,
        "PRNN-ABC without adaptation against `exact-qp` (the same law with the network replaced by its equilibrium), regulation from 0.5 rad at 10 N (the bound is active for the first tenths of a second), analytic plant, 6 s. Over the network rate at h = 1 ms, then over the step size at a rate of 1000 1/s. Data in `lag.json`, figure `network-lag.png` (log axes).\n"
    );
    let _ = writeln!(w, "![network lag](network-lag.png)\n");
    let lag_table = |w: &mut String, points: &[LagPoint], by_rate: bool| {
        let _ = writeln!(
            w,
            "| {} | PRNN-ABC settling / s | exact-qp settling / s | PRNN-ABC integral u^2 | exact-qp integral u^2 | PRNN-ABC raw outside bound / s | PRNN-ABC fell |\n|---|---|---|---|---|---|---|",
            if by_rate { "rate / (1/s)" } else { "step / ms" }
        );
        let key_of = |p: &LagPoint| if by_rate { p.prnn_rate } else { p.step_size };
        let mut ours: Vec<&LagPoint> = points
            .iter()
            .filter(|p| p.controller == "prnn-abc-no-rls")
            .collect();
        ours.sort_by(|a, b| key_of(a).total_cmp(&key_of(b)));
        for p in ours {
            let Some(q) = points
                .iter()
                .find(|q| q.controller == "exact-qp" && key_of(q) == key_of(p))
            else {
                continue;
            };
            let key = if by_rate {
                f(p.prnn_rate)
            } else {
                f(p.step_size * 1e3)
            };
            let _ = writeln!(
                w,
                "| {key} | {} | {} | {} | {} | {} | {} |",
                f(p.outcome.settling_time),
                f(q.outcome.settling_time),
                f(p.outcome.integral_u2),
                f(q.outcome.integral_u2),
                f(p.outcome.time_outside_bound),
                if p.outcome.fell { "**yes**" } else { "no" }
            );
        }
        let _ = writeln!(w);
    };
    lag_table(w, d.lag_rate, true);
    lag_table(w, d.lag_step, false);

    // Robustness.
    let _ = writeln!(w, "## Robustness over Monte-Carlo samples\n");
    let _ = writeln!(
        w,
        "`{}` ({}), two sensor variants of it and three of unmodelled dynamics (on fewer draws: their first). Every controller runs every draw, so the controllers are compared in pairs on the same draws: `prnn-abc` better / other better counts the draws on which each has the lower RMS error after 5 s (draws on which both fall are ties), with the two-sided p-value of the exact sign test, and the median over the draws of the ratio of the two errors (other / `prnn-abc`) with its bootstrap interval, the effect size. Falls are counted, not dropped: a fallen run's error is taken as pi/2 rad (the fall angle) in the mean over every run and in the paired comparisons; the mean over the runs that stayed up is given beside it. Each sample runs at a stated tuning: the defaults, or every controller tuned to one settling time on `regulation-0.2` (the gains are in the tables). Shares carry 95 % Wilson intervals, means and medians 95 % percentile-bootstrap intervals (2,000 resamples). Rows in `robustness/<sample>/runs.csv`, statistics in `robustness.json`.\n",
        d.robustness.display(),
        d.samples.first().map(|s| s.description.as_str()).unwrap_or("")
    );
    for sample in d.samples {
        let _ = writeln!(
            w,
            "### {}: {}; {}\n\n{} draws, {:.0} s.\n",
            sample.name,
            sample.variant,
            sample.tuning.description,
            sample.draws,
            sample.wall_time_s
        );
        let _ = writeln!(w, "{}", sample_table(sample));
    }

    // The effort front.
    let _ = writeln!(w, "## Tracking against effort over the gain\n");
    let _ = writeln!(
        w,
        "Every controller at {} gains (c1 = c2 from 2.5 to 16 1/s with r from 1 to 1e-4 1/N^2, slowest first) on the first draws of the robustness sample: the mean RMS error after 5 s over every run (falls at pi/2) against the mean integral of u^2 of the runs that stayed up. Data in `front.json`.\n\n![tracking against effort](effort-front.png)\n",
        FRONT_GAINS.len()
    );
    let _ = writeln!(
        w,
        "| controller | gain | fell | mean RMS error after 5 s, every run / rad [95 % CI] | mean integral u^2 / N^2 s |\n|---|---|---|---|---|"
    );
    for c in d.front {
        let _ = writeln!(
            w,
            "| `{}` | {} = {} | {} | {} [{}, {}] | {} |",
            c.controller,
            c.gain_name,
            f(c.gain),
            c.fell,
            f(c.mean_rms_all),
            f(c.mean_rms_all_ci[0]),
            f(c.mean_rms_all_ci[1]),
            f(c.mean_integral_u2)
        );
    }
    let _ = writeln!(w);

    // The delay sweep.
    let _ = writeln!(w, "## Measurement delay from 1 to 50 ms\n");
    let _ = writeln!(
        w,
        "The share of the first draws of the robustness sample balanced within 5 s (and the falls) with the measurement delayed by whole communication steps, at the defaults and at `prnn-abc`'s speed. The MPCs run up to {MPC_DELAY_LIMIT} ms only: beyond, their interior-point solver takes seconds per run. Data in `delay.json`.\n"
    );
    for tune in ["defaults", "prnn-abc-speed"] {
        let points: Vec<&DelayPoint> = d.delays.iter().filter(|p| p.tuning == tune).collect();
        if points.is_empty() {
            continue;
        }
        let _ = writeln!(w, "### {tune} ({} draws per delay)\n", points[0].draws);
        let _ = write!(w, "| controller |");
        for p in &points {
            let _ = write!(w, " {} ms |", p.delay_ms);
        }
        let _ = writeln!(w, "\n|---|{}", "---|".repeat(points.len()));
        for kind in ControllerKind::ALL {
            let c = kind.name();
            if !points[0].controllers.iter().any(|st| st.controller == c) {
                continue;
            }
            let _ = write!(w, "| `{c}` |");
            for p in &points {
                match p.controllers.iter().find(|st| st.controller == c) {
                    Some(st) => {
                        let _ = write!(
                            w,
                            " {:.1} % ({} fell) |",
                            100.0 * st.balanced_share,
                            st.fell
                        );
                    }
                    None => {
                        let _ = write!(w, " - |");
                    }
                }
            }
            let _ = writeln!(w);
        }
        let _ = writeln!(w);
    }

    // Margins.
    let _ = writeln!(w, "## Stability margins of the loops\n");
    let _ = writeln!(
        w,
        "Each loop linearised at the upright and broken at the plant's input, measured on the sampled-data loop itself (the zero-order hold at 1 ms, the analytic plant with RK4, the controller with its estimator; `prnn_cosim::studies::margins`): the gain limits `k_low < k < k_high` of a factor on the applied force (the plant is open-loop unstable, so there is a lower one), the extra input delay the loop tolerates, and the phase margin at the gain crossover from the loop's frequency response (a small sine injected at the input). `PM/omega_c` is the delay the phase margin predicts. The runs start from 1e-6 rad after 3 s at rest: the estimators of the parameter-adapting controllers barely adapt at that amplitude, so their rows hold for small signals only (their RLS is not linear). Data in `margins.json`.\n"
    );
    for m in d.margins {
        let _ = writeln!(w, "### {}\n", m.tuning);
        let _ = writeln!(w, "{}", crate::studies::margins::table(&m.controllers));
    }

    // Sensitivity.
    let _ = writeln!(
        w,
        "## The network rate of `prnn-abc` under model error, noise and delay\n"
    );
    let _ = writeln!(
        w,
        "`prnn-abc` over the network rate lambda on the first draws of each robustness sample. Data in `sensitivity.json`. Where the bound is inactive the network's equilibrium is phi = 0 and its output the exact `-P/Q` whatever lambda, so the rate only matters while the bound binds.\n"
    );
    let _ = writeln!(
        w,
        "| sample | lambda / (1/s) | runs | balanced | mean RMS error after 5 s / rad [95 % CI] |\n|---|---|---|---|---|"
    );
    for p in d.sensitivity {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {:.1} % | {} [{}, {}] |",
            p.variant,
            f(p.prnn_rate),
            p.runs,
            100.0 * p.balanced_share,
            f(p.mean_rms),
            f(p.mean_rms_ci[0]),
            f(p.mean_rms_ci[1])
        );
    }
    let _ = writeln!(w);

    claims(w, d, cites);

    let _ = writeln!(w, "## Reproducing\n");
    let _ = writeln!(
        w,
        "`cargo xtask fmu` then `prnn-cosim report` (or `cargo xtask report`); `--quick` for the test command's version. Sections and their wall time in this run:\n"
    );
    for (name, t) in timings {
        let _ = writeln!(w, "- {name}: {t:.1} s");
    }
    s
}

/// The paper's claims against the numbers.
fn claims(w: &mut String, d: &Data, cites: &mut Cites) {
    let _ = writeln!(w, "## The paper's claims against the numbers\n");
    let res = "results.json";
    let roa = "roa.json";
    let rob = "robustness.json";
    let share = |cites: &mut Cites, c: &str, e: f64, dd: f64| {
        let v = d.map(c, e, dd).map_or(f64::NAN, |m| m.share_of_recoverable);
        cites.pct(v, 1, roa, roa_path(c, e, dd, "share_of_recoverable"))
    };

    // Asymptotic stability.
    let reg_ok = d
        .rows
        .iter()
        .filter(|r| r.controller == "prnn-abc" && r.scenario.starts_with("regulation-"))
        .filter(|r| !r.fell && r.balance_time <= 5.0)
        .count();
    let reg_all = d
        .rows
        .iter()
        .filter(|r| r.controller == "prnn-abc" && r.scenario.starts_with("regulation-"))
        .count();
    let ours = share(cites, "prnn-abc", 0.0, 0.0);
    let lqr = share(cites, "lqr", 0.0, 0.0);
    let mpc = share(cites, "mpc", 0.0, 0.0);
    let step = d.result("step-disturbance", "prnn-abc-no-rls", "analytic");
    let step_text = step.map(|r| {
        cites.num(
            r.rms_error_after_5s,
            res,
            result_path(
                "step-disturbance",
                "prnn-abc-no-rls",
                "analytic",
                "rms_error_after_5s",
            ),
        )
    });
    let _ = writeln!(
        w,
        "**Asymptotic stability (Theorem 2).** PRNN-ABC balances {reg_ok} of the {reg_all} regulation runs (both plants). The stability is local: at 10 N it balances {ours} % of the recoverable set's cells, `lqr` {lqr} %, `mpc` {mpc} %; global stability under a bound is impossible (ERRATA 8), and every controller's region is bounded by the same physics. With the step disturbance and no estimate the error does not go to zero (RMS {} rad after 5 s), because d drops out of eq. 12-18 (ERRATA 2: only ultimate boundedness holds for d != 0); every controller with the disturbance estimate removes most of it (the scenario tables).\n",
        step_text.unwrap_or_else(|| "-".into())
    );

    // Optimal control effort.
    let _ = writeln!(
        w,
        "**Optimal control effort.** The QP is instantaneous: it minimises a weighted sum of the force and the backstepping residual at each instant, not a cost over the trajectory, and its solution is the saturated backstepping force scaled by T B^2/(T B^2 + R) (ERRATA B.3). Effort only compares at equal speed: see the headline's matched-settling comparison and the Pareto figure.\n"
    );

    // Constraint satisfaction: in the headline.
    let _ = writeln!(
        w,
        "**Constraint satisfaction.** See the headline: the applied force is always within the bound, the network's raw output is not; the MPC holds the bound as a constraint of its QP.\n"
    );

    // Fast convergence.
    let exact = d
        .lag_rate
        .iter()
        .find(|p| p.controller == "exact-qp")
        .map(|p| p.outcome);
    let mut by_rate: Vec<&LagPoint> = d
        .lag_rate
        .iter()
        .filter(|p| p.controller == "prnn-abc-no-rls")
        .collect();
    by_rate.sort_by(|a, b| a.prnn_rate.total_cmp(&b.prnn_rate));
    if let Some(exact) = exact {
        let matches = |p: &LagPoint| {
            !p.outcome.fell
                && (p.outcome.settling_time - exact.settling_time).abs()
                    <= 0.01 * exact.settling_time + 1e-3
                && (p.outcome.integral_u2 - exact.integral_u2).abs() <= 0.01 * exact.integral_u2
        };
        let within = by_rate
            .iter()
            .enumerate()
            .find(|(i, _)| by_rate[*i..].iter().all(|p| matches(p)))
            .map(|(_, p)| p.prnn_rate);
        let within_text = within
            .map(|r| {
                cites.num(
                    r,
                    "lag.json",
                    format!("over_prnn_rate/controller=prnn-abc-no-rls/prnn_rate={r:?}/prnn_rate"),
                )
            })
            .unwrap_or_else(|| "none of the rates tried".into());
        let _ = writeln!(
            w,
            "**Fast convergence of the network.** The network's rate is lambda = 1/vartheta (ERRATA 6, 9), and on an active bound it converges at lambda/Q only (ERRATA 8, 22). At h = 1 ms PRNN-ABC matches `exact-qp` to 1 % in settling time and integral of u^2 from a rate of {within_text} 1/s on. The network is a first-order lag on the way to the exact clip (ERRATA B.3), so at best it reproduces `exact-qp`.\n"
        );
    }

    // Adaptation.
    if let (Some(ours), Some(mode3), Some(robust), Some(paper)) = (
        d.stats("nominal", "prnn-abc"),
        d.stats("nominal", "prnn-abc-disturbance-rls"),
        d.stats("nominal", "prnn-abc-robust"),
        d.stats("nominal", "prnn-abc-paper-rls"),
    ) {
        let a = cites.pct(
            ours.balanced_share,
            1,
            rob,
            stats_path("nominal", "prnn-abc", "balanced_share"),
        );
        let a3 = cites.pct(
            mode3.balanced_share,
            1,
            rob,
            stats_path("nominal", "prnn-abc-disturbance-rls", "balanced_share"),
        );
        let b = cites.pct(
            robust.balanced_share,
            1,
            rob,
            stats_path("nominal", "prnn-abc-robust", "balanced_share"),
        );
        let c = cites.pct(
            paper.balanced_share,
            1,
            rob,
            stats_path("nominal", "prnn-abc-paper-rls", "balanced_share"),
        );
        let _ = writeln!(
            w,
            "**Adaptation.** Over the robustness sample the share balanced within 5 s is {a} % with the informed estimator (the FMU's default; beyond the paper), {a3} % with the disturbance RLS, {b} % with the robust RLS and {c} % with the paper's RLS, which is structurally near-degenerate and drifts to non-physical estimates under a disturbance (ERRATA B.7, 14-16). Whether the estimates themselves come closer to the truth is measured by `prnn-cosim estimator-sweep` (the docs/estimator.md), not here.\n"
        );
    }
}
