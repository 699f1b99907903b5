//! The headline of `REPORT.md` (also written alone as `headline.md`): the comparison at equal
//! speed both ways and at the defaults, what each estimate adds, the law on the same estimates,
//! effort, noise and delay, margins, unmodelled dynamics and the bound; every number cited.

use super::citations::{f, result_path, stats_path, Cites};
use super::collect::{TUNED, UNMODELLED};
use super::data::{ControllerStats, Data, SampleReport};
use std::fmt::Write as _;

/// The headline's table: every controller on the robustness sample at one tuning (its gain
/// named), with the falls, the mean error over every run and over the runs that stayed up, and
/// the paired comparison with `prnn-abc` with its effect size.
pub(super) fn sample_table(sample: &SampleReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| group | controller | gain | fell | balanced [95 % CI] | mean RMS error after 5 s, every run (falls at pi/2) / rad [95 % CI] | the same, runs that stayed up | mean integral u^2 / N^2 s | `prnn-abc` better / other better (sign test p) | median error ratio other / `prnn-abc` [95 % CI] |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for c in &sample.controllers {
        let _ = writeln!(
            s,
            "| {} | `{}` | {} = {} | {} | {:.1} % [{:.1}, {:.1}] | {} [{}, {}] | {} [{}, {}] | {} | {} | {} |",
            c.group,
            c.controller,
            c.gain_name,
            f(c.gain),
            c.fell,
            100.0 * c.balanced_share,
            100.0 * c.balanced_ci[0],
            100.0 * c.balanced_ci[1],
            f(c.mean_rms_all),
            f(c.mean_rms_all_ci[0]),
            f(c.mean_rms_all_ci[1]),
            f(c.mean_rms),
            f(c.mean_rms_ci[0]),
            f(c.mean_rms_ci[1]),
            f(c.mean_integral_u2),
            c.versus_prnn_abc
                .map(|p| format!(
                    "{} / {} (p = {})",
                    p.prnn_abc_better,
                    p.other_better,
                    f(p.p_value)
                ))
                .unwrap_or_else(|| "-".into()),
            c.versus_prnn_abc
                .map(|p| format!(
                    "{} [{}, {}]",
                    f(p.median_ratio),
                    f(p.median_ratio_ci[0]),
                    f(p.median_ratio_ci[1])
                ))
                .unwrap_or_else(|| "-".into()),
        );
    }
    s
}

/// One ranking sentence of a sample: the lowest mean error over every run, `prnn-abc`'s, and
/// `prnn-abc` against the best other controller and against `lqr-dob` on the same draws.
fn ranking(d: &Data, cites: &mut Cites, sample: &str) -> String {
    let r = "robustness.json";
    let mut s = String::new();
    let Some(x) = d.sample(sample) else {
        return s;
    };
    let Some(ours) = d.stats(sample, "prnn-abc") else {
        return s;
    };
    let mut ranked: Vec<&ControllerStats> = x
        .controllers
        .iter()
        .filter(|c| c.mean_rms_all.is_finite())
        .collect();
    ranked.sort_by(|a, b| a.mean_rms_all.total_cmp(&b.mean_rms_all));
    let place = ranked
        .iter()
        .position(|c| c.controller == "prnn-abc")
        .map_or(0, |p| p + 1);
    let mean_of = |cites: &mut Cites, c: &str| {
        let m = d.stats(sample, c).map_or(f64::NAN, |st| st.mean_rms_all);
        let lo = d
            .stats(sample, c)
            .map_or(f64::NAN, |st| st.mean_rms_all_ci[0]);
        let hi = d
            .stats(sample, c)
            .map_or(f64::NAN, |st| st.mean_rms_all_ci[1]);
        format!(
            "{} rad [{}, {}]",
            cites.num(m, r, stats_path(sample, c, "mean_rms_all")),
            cites.num(lo, r, stats_path(sample, c, "mean_rms_all_ci/0")),
            cites.num(hi, r, stats_path(sample, c, "mean_rms_all_ci/1"))
        )
    };
    let om = mean_of(cites, "prnn-abc");
    let fell = cites.int(ours.fell, r, stats_path(sample, "prnn-abc", "fell"));
    let _ = write!(
        s,
        "`prnn-abc` has a mean RMS error after 5 s of {om} over every run ({fell} falls), ranked {} of {}",
        ordinal(place),
        ranked.len()
    );
    let mut others: Vec<&str> = Vec::new();
    if let Some(best) = ranked.iter().find(|c| c.controller != "prnn-abc") {
        others.push(&best.controller);
    }
    if !others.contains(&"lqr-dob") && d.stats(sample, "lqr-dob").is_some() {
        others.push("lqr-dob");
    }
    let mut parts = Vec::new();
    for c in others {
        let Some(p) = d.stats(sample, c).and_then(|st| st.versus_prnn_abc) else {
            continue;
        };
        let m = mean_of(cites, c);
        let ratio = cites.num(
            p.median_ratio,
            r,
            stats_path(sample, c, "versus_prnn_abc/median_ratio"),
        );
        let lo = cites.num(
            p.median_ratio_ci[0],
            r,
            stats_path(sample, c, "versus_prnn_abc/median_ratio_ci/0"),
        );
        let hi = cites.num(
            p.median_ratio_ci[1],
            r,
            stats_path(sample, c, "versus_prnn_abc/median_ratio_ci/1"),
        );
        let a = cites.int(
            p.prnn_abc_better,
            r,
            stats_path(sample, c, "versus_prnn_abc/prnn_abc_better"),
        );
        let b = cites.int(
            p.other_better,
            r,
            stats_path(sample, c, "versus_prnn_abc/other_better"),
        );
        let pv = cites.num(
            p.p_value,
            r,
            stats_path(sample, c, "versus_prnn_abc/p_value"),
        );
        let fell = cites.int(
            d.stats(sample, c).map_or(0, |st| st.fell),
            r,
            stats_path(sample, c, "fell"),
        );
        parts.push(format!(
            "`{c}` {m} ({fell} falls; its error over `prnn-abc`'s has a median ratio of {ratio} [{lo}, {hi}], `prnn-abc` lower on {a} draws, `{c}` on {b}, p = {pv})"
        ));
    }
    if !parts.is_empty() {
        let _ = write!(s, "; {}", parts.join("; "));
    }
    let _ = write!(s, ".");
    s
}

fn ordinal(k: usize) -> String {
    match k {
        1 => "1st".into(),
        2 => "2nd".into(),
        3 => "3rd".into(),
        k => format!("{k}th"),
    }
}

pub(super) fn headline(d: &Data, cites: &mut Cites) -> String {
    let mut s = String::new();
    let t = "tuning.json";
    let r = "robustness.json";
    let draws = d.sample("nominal").map_or(0, |x| x.draws);
    let draws = cites.int(draws, r, "name=nominal/draws".into());
    // At equal speed, both ways.
    for (sample, target, what) in [
        (
            "nominal-prnn-abc-speed",
            d.tuning.target_settling_time,
            "target_settling_time",
        ),
        (
            "nominal-lqr-speed",
            d.tuning.fast_target_settling_time,
            "fast_target_settling_time",
        ),
    ] {
        if d.sample(sample).is_none() {
            continue;
        }
        let tt = cites.num(target, t, what.into());
        let (title, whose, list) = if sample == "nominal-prnn-abc-speed" {
            (
                "At equal speed, `prnn-abc`'s",
                "`prnn-abc`'s at its defaults",
                "matched",
            )
        } else {
            (
                "At equal speed, the LQR's",
                "the default `lqr`'s",
                "matched_fast",
            )
        };
        let gain = |cites: &mut Cites, c: &str| {
            let g = if list == "matched" {
                d.matched(c)
            } else {
                d.matched_fast(c)
            };
            g.map(|p| cites.num(p.gain, t, format!("{list}/controller={c}/gain")))
                .unwrap_or_else(|| "-".into())
        };
        let bs = gain(cites, "exact-qp");
        let lq = gain(cites, "lqr");
        let _ = writeln!(
            s,
            "**{title}.** Every controller tuned so that it settles `regulation-0.2` in {tt} s ({whose}, within 2 %: c1 = c2 = {bs} 1/s for `exact-qp`, r = {lq} 1/N^2 for `lqr`; each controller's gain is in the table of the report), over the robustness sample ({draws} draws, the same for every controller): {}\n",
            ranking(d, cites, sample)
        );
    }
    // At the defaults, named as such.
    if d.sample("nominal").is_some() {
        let st = d.result("regulation-0.2", "lqr", "analytic");
        let lqr_settling = cites.num(
            st.map_or(f64::NAN, |x| x.settling_time),
            "results.json",
            result_path("regulation-0.2", "lqr", "analytic", "settling_time"),
        );
        let ours = cites.num(
            d.tuning.target_settling_time,
            t,
            "target_settling_time".into(),
        );
        let r_default = cites.num(
            d.stats("nominal", "lqr").map_or(f64::NAN, |x| x.gain),
            r,
            stats_path("nominal", "lqr", "gain"),
        );
        let _ = writeln!(
            s,
            "**At the default gains** (c1 = c2 = 5 1/s, r = {r_default} 1/N^2: the LQR settles `regulation-0.2` in {lqr_settling} s, `prnn-abc` in {ours} s, so this compares tunings as much as methods): {}\n",
            ranking(d, cites, "nominal")
        );
    }
    // The disturbance estimate against the parameter adaptation, within the family (the same
    // gains).
    if let (Some(dob), Some(ours), Some(fixed)) = (
        d.stats("nominal", "prnn-abc-dob"),
        d.stats("nominal", "prnn-abc"),
        d.stats("nominal", "prnn-abc-no-rls"),
    ) {
        let fm = cites.num(
            fixed.mean_rms_all,
            r,
            stats_path("nominal", "prnn-abc-no-rls", "mean_rms_all"),
        );
        let dm = cites.num(
            dob.mean_rms_all,
            r,
            stats_path("nominal", "prnn-abc-dob", "mean_rms_all"),
        );
        let om = cites.num(
            ours.mean_rms_all,
            r,
            stats_path("nominal", "prnn-abc", "mean_rms_all"),
        );
        let _ = write!(
            s,
            "**What each estimate adds.** Within the PRNN-ABC family (the same gains, c1 = c2 = 5 1/s) the mean error over every run goes from {fm} rad with the fixed model to {dm} rad with the disturbance estimate alone (`prnn-abc-dob`) and {om} rad with the parameters adapted as well (`prnn-abc`)."
        );
        if let Some(p) = dob.versus_prnn_abc {
            let a = cites.int(
                p.prnn_abc_better,
                r,
                stats_path("nominal", "prnn-abc-dob", "versus_prnn_abc/prnn_abc_better"),
            );
            let b = cites.int(
                p.other_better,
                r,
                stats_path("nominal", "prnn-abc-dob", "versus_prnn_abc/other_better"),
            );
            let ratio = cites.num(
                p.median_ratio,
                r,
                stats_path("nominal", "prnn-abc-dob", "versus_prnn_abc/median_ratio"),
            );
            let _ = write!(
                s,
                " The parameter RLS lowers the error against the disturbance estimate alone on {a} draws and raises it on {b} (median ratio {ratio})."
            );
        }
        let _ = writeln!(s);
        let _ = writeln!(s);
    }
    // The law against the estimates: the LQR redesigned on prnn-abc's estimates, at equal speed.
    for sample in ["nominal-prnn-abc-speed", "nominal-lqr-speed"] {
        let (Some(ad), Some(dob)) = (d.stats(sample, "lqr-adaptive"), d.stats(sample, "lqr-dob"))
        else {
            continue;
        };
        let Some(p) = ad.versus_prnn_abc else {
            continue;
        };
        let speed = if sample == "nominal-prnn-abc-speed" {
            "`prnn-abc`'s speed"
        } else {
            "the LQR's speed"
        };
        let am = cites.num(
            ad.mean_rms_all,
            r,
            stats_path(sample, "lqr-adaptive", "mean_rms_all"),
        );
        let dm = cites.num(
            dob.mean_rms_all,
            r,
            stats_path(sample, "lqr-dob", "mean_rms_all"),
        );
        let om = cites.num(
            d.stats(sample, "prnn-abc")
                .map_or(f64::NAN, |x| x.mean_rms_all),
            r,
            stats_path(sample, "prnn-abc", "mean_rms_all"),
        );
        let ratio = cites.num(
            p.median_ratio,
            r,
            stats_path(sample, "lqr-adaptive", "versus_prnn_abc/median_ratio"),
        );
        let lo = cites.num(
            p.median_ratio_ci[0],
            r,
            stats_path(sample, "lqr-adaptive", "versus_prnn_abc/median_ratio_ci/0"),
        );
        let hi = cites.num(
            p.median_ratio_ci[1],
            r,
            stats_path(sample, "lqr-adaptive", "versus_prnn_abc/median_ratio_ci/1"),
        );
        let a = cites.int(
            p.prnn_abc_better,
            r,
            stats_path(sample, "lqr-adaptive", "versus_prnn_abc/prnn_abc_better"),
        );
        let b = cites.int(
            p.other_better,
            r,
            stats_path(sample, "lqr-adaptive", "versus_prnn_abc/other_better"),
        );
        let _ = writeln!(
            s,
            "**The law on the same estimates, at {speed}.** `lqr-adaptive`, the LQR redesigned from `prnn-abc`'s estimated parameters with `prnn-abc`'s disturbance estimate (the same estimator, run by the master), has a mean error over every run of {am} rad, against {om} rad for `prnn-abc` and {dm} rad for `lqr-dob` (the LQR with the disturbance observer alone): the median ratio of its error to `prnn-abc`'s is {ratio} [{lo}, {hi}], `prnn-abc` lower on {a} draws and `lqr-adaptive` on {b}. Against `lqr-dob` this measures the estimator (the parameters and its disturbance estimate, which is not the observer's); against `prnn-abc`, the law.\n"
        );
    }
    // Matched tuning: effort.
    if let Some(ours) = d.matched("prnn-abc") {
        let target = cites.num(
            d.tuning.target_settling_time,
            t,
            "target_settling_time".into(),
        );
        let _ = write!(
            s,
            "**Effort at equal speed.** On `regulation-0.2` at {target} s:"
        );
        let mut parts = Vec::new();
        for kind in TUNED {
            let c = kind.name();
            if let Some(m) = d.matched(c) {
                let u2 = cites.num(
                    m.integral_u2,
                    t,
                    format!("matched/controller={c}/integral_u2"),
                );
                parts.push(format!("`{c}` {u2}"));
            } else {
                parts.push(format!("`{c}` cannot reach it in the searched range"));
            }
        }
        let _ = write!(s, " integral of u^2 (N^2 s) {}.", parts.join(", "));
        let cheapest = d
            .tuning
            .matched
            .iter()
            .min_by(|a, b| a.integral_u2.total_cmp(&b.integral_u2));
        if let Some(c) = cheapest {
            let _ = write!(
                s,
                " The least effort at this speed is `{}`'s{}. Over the robustness sample the fair picture is a front, tracking against effort over each controller's gain (the report's effort front).",
                c.controller,
                if c.controller == ours.controller {
                    ""
                } else {
                    ", not `prnn-abc`'s"
                }
            );
        }
        let _ = writeln!(s);
        let _ = writeln!(s);
    }
    // Sensors: noise and delay, at prnn-abc's speed.
    let mut sensors = Vec::new();
    for sample in ["noise-prnn-abc-speed", "delay-prnn-abc-speed"] {
        let Some(x) = d.sample(sample) else { continue };
        let mut parts = Vec::new();
        for c in ["prnn-abc", "prnn-abc-dob", "lqr-dob", "mpc-dob"] {
            if let Some(st) = d.stats(sample, c) {
                let fell = cites.int(st.fell, r, stats_path(sample, c, "fell"));
                let ok = cites.pct(
                    st.balanced_share,
                    1,
                    r,
                    stats_path(sample, c, "balanced_share"),
                );
                parts.push(format!("`{c}` falls in {fell} and balances {ok} %"));
            }
        }
        let draws = cites.int(x.draws, r, format!("name={sample}/draws"));
        let what = if sample.starts_with("noise") {
            "sensor noise"
        } else {
            "one period of delay"
        };
        sensors.push(format!("with {what} ({draws} draws) {}", parts.join(", ")));
    }
    if !sensors.is_empty() {
        let _ = write!(
            s,
            "**Noise and delay**, at `prnn-abc`'s speed. {}.",
            capitalised(&sensors.join("; "))
        );
        // The longest delay at which each of two controllers still balances every draw.
        let mut longest = Vec::new();
        for c in ["prnn-abc", "lqr-dob"] {
            let best = d
                .delays
                .iter()
                .filter(|p| p.tuning == "prnn-abc-speed")
                .filter(|p| {
                    p.controllers
                        .iter()
                        .any(|st| st.controller == c && st.balanced_share >= 0.95)
                })
                .map(|p| p.delay_s)
                .fold(f64::NAN, f64::max);
            if best.is_finite() {
                let ms = 1e3 * best;
                let text = cites.num(
                    ms,
                    "delay.json",
                    format!("tuning=prnn-abc-speed/delay_ms={ms:?}/delay_ms"),
                );
                longest.push(format!("`{c}` up to {text} ms"));
            }
        }
        if !longest.is_empty() {
            let _ = write!(
                s,
                " Over 1 to 50 ms of measurement delay the longest delay at which a controller still balances at least 95 % of the draws is: {}.",
                longest.join(", ")
            );
        }
        let _ = writeln!(s, "\n");
    }
    // Margins at prnn-abc's speed.
    if let Some(m) = d.margins.iter().find(|m| m.tuning == "prnn-abc-speed") {
        let mut parts = Vec::new();
        for c in [
            "prnn-abc",
            "prnn-abc-dob",
            "exact-qp",
            "lqr",
            "lqr-dob",
            "lqr-adaptive",
        ] {
            if let Some(x) = m.controllers.iter().find(|x| x.controller == c) {
                let dm = cites.num(
                    x.delay_margin,
                    "margins.json",
                    format!("tuning=prnn-abc-speed/controllers/controller={c}/delay_margin"),
                );
                let pm = cites.num(
                    x.phase_margin,
                    "margins.json",
                    format!("tuning=prnn-abc-speed/controllers/controller={c}/phase_margin"),
                );
                parts.push(format!("`{c}` {dm} s ({pm} degrees of phase)"));
            }
        }
        let _ = writeln!(
            s,
            "**Margins**, at `prnn-abc`'s speed, of the loop linearised at the upright with the hold and the estimator in it: the extra input delay each loop tolerates is {}. One period of delay is 1 ms.\n",
            parts.join(", ")
        );
    }
    // Unmodelled dynamics, at prnn-abc's speed.
    let mut unmodelled = Vec::new();
    for (variant, _, _, _) in UNMODELLED {
        let sample = format!("{variant}-prnn-abc-speed");
        let Some(x) = d.sample(&sample) else { continue };
        let mut parts = Vec::new();
        for c in ["prnn-abc", "prnn-abc-dob", "lqr-dob", "lqr-adaptive"] {
            if let Some(st) = d.stats(&sample, c) {
                let m = cites.num(st.mean_rms_all, r, stats_path(&sample, c, "mean_rms_all"));
                let fell = cites.int(st.fell, r, stats_path(&sample, c, "fell"));
                parts.push(format!("`{c}` {m} rad ({fell} falls)"));
            }
        }
        let draws = cites.int(x.draws, r, format!("name={sample}/draws"));
        let what = match variant {
            "actuator-lag" => "a 5 ms actuator lag",
            "friction" => "1 N of Coulomb friction at the cart",
            _ => "the rapier plant",
        };
        unmodelled.push(format!("with {what} ({draws} draws) {}", parts.join(", ")));
    }
    if !unmodelled.is_empty() {
        let _ = writeln!(
            s,
            "**Unmodelled dynamics**, at `prnn-abc`'s speed, mean error over every run: {}.\n",
            unmodelled.join("; ")
        );
    }
    // Bound handling, applied force against applied force.
    let worst = d
        .rows
        .iter()
        .filter(|r| r.controller.starts_with("prnn-abc"))
        .max_by(|a, b| a.time_outside_bound.total_cmp(&b.time_outside_bound));
    if let Some(w) = worst {
        let text = cites.num(
            w.time_outside_bound,
            "results.json",
            result_path(&w.scenario, &w.controller, &w.plant, "time_outside_bound"),
        );
        let _ = writeln!(
            s,
            "**The bound.** The network's raw output `u_prnn` lies outside the bound for up to {text} s of a shipped scenario's run (`{}` on `{}`, {} plant); the FMU projects it (ERRATA B.2), as every baseline but the MPC clips its command, and the MPC plans within the bound.\n",
            w.controller,
            w.scenario,
            w.plant,
        );
    }
    let _ = writeln!(
        s,
        "The robustness sample at `prnn-abc`'s speed:\n\n{}",
        d.sample("nominal-prnn-abc-speed")
            .or(d.sample("nominal"))
            .map(sample_table)
            .unwrap_or_default()
    );
    s
}

fn capitalised(text: &str) -> String {
    let mut c = text.chars();
    c.next()
        .map(|first| first.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}
