//! The quick report (5 x 5 region-of-attraction grids, a few draws per robustness sample, a short
//! tuning sweep): every file it promises, one results row per scenario, controller and plant, and
//! the properties the rows must have whatever the numbers.

use prnn_cosim::report::{run, Options};
use std::collections::BTreeSet;

#[test]
fn a_small_report_has_every_row_figure_and_section() {
    let root = xtask::package::workspace_root();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let options = Options {
        out: out.clone(),
        fmu: xtask::package::build_fmu(false).unwrap(),
        scenarios: root.join("scenarios"),
        robustness: root.join("sweeps/robustness.toml"),
        roa_points: 5,
        quick: true,
    };
    let md = std::fs::read_to_string(run(&options).unwrap()).unwrap();
    for section in [
        "## Headline",
        "## Settling time against effort",
        "## Every shipped scenario",
        "## Regions of attraction",
        "## The cost of the network's lag",
        "## Robustness over Monte-Carlo samples",
        "### noise",
        "### delay",
        "## The network rate of `prnn-abc`",
        "**Asymptotic stability",
        "**Optimal control effort",
        "**Constraint satisfaction",
        "**Fast convergence of the network",
        "**Adaptation",
    ] {
        assert!(md.contains(section), "REPORT.md lacks {section}");
    }
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let scenarios: Vec<String> = std::fs::read_dir(root.join("scenarios"))
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "toml").then(|| p.file_stem().unwrap().to_string_lossy().into())
        })
        .collect();
    let controllers: Vec<&str> = prnn_cosim::controllers::ControllerKind::ALL
        .iter()
        .map(|k| k.name())
        .collect();
    assert_eq!(rows.len(), scenarios.len() * controllers.len() * 2);
    let keys: BTreeSet<(String, String, String)> = rows
        .iter()
        .map(|r| {
            (
                r["scenario"].as_str().unwrap().to_string(),
                r["controller"].as_str().unwrap().to_string(),
                r["plant"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    for s in &scenarios {
        for &c in &controllers {
            for p in ["analytic", "rapier"] {
                assert!(
                    keys.contains(&(s.clone(), c.into(), p.into())),
                    "{s} {c} {p}"
                );
            }
        }
    }
    for r in &rows {
        for k in [
            "fell",
            "settling_time",
            "overshoot_percent",
            "max_abs_u",
            "time_outside_bound",
            "rms_error_after_5s",
            "integral_u2",
        ] {
            assert!(r.get(k).is_some(), "{r} lacks {k}");
        }
        // The MPC's bound is a hard constraint: its raw command is never outside.
        if r["controller"] == "mpc" || r["controller"] == "mpc-dob" {
            assert_eq!(r["time_outside_bound"].as_f64(), Some(0.0), "{r}");
        }
    }
    for file in [
        "REPORT.md",
        "headline.md",
        "roa.json",
        "lag.json",
        "robustness.json",
        "tuning.json",
        "tuning-pareto.png",
        "sensitivity.json",
        "cost.json",
        "citations.json",
        "network-lag.png",
        "controllers-regulation-0.5.png",
        "region-of-attraction-prnn-abc.png",
        "region-of-attraction-mpc.png",
        "region-of-attraction-prnn-abc-model-error--50.png",
        "region-of-attraction-prnn-abc-paper-rls-model-error-+50.png",
        "region-of-attraction-lqr-dob-disturbance-2.png",
        "robustness/nominal/runs.csv",
        "robustness/noise/summary.json",
        "robustness/delay/runs.csv",
    ] {
        assert!(out.join(file).is_file(), "missing {file}");
    }
}
