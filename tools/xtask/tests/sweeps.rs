//! Sweeps: sweeps/smoke.toml whole against its 4 shards merged, the merge's refusals, the batch
//! systems' environment variables and the sample's independence of sharding.

use prnn_cosim::studies::sweep::{merge, read_rows, run, Options, Shard, Sweep};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    xtask::package::workspace_root()
}

fn options(shard: Option<Shard>, threads: usize, fmu: &Path) -> Options {
    Options {
        threads: Some(threads),
        shard,
        fmu: Some(fmu.to_path_buf()),
        progress: false,
        resume: false,
        run_timeout: None,
    }
}

#[test]
fn smoke_sweep_whole_equals_its_four_shards_merged() {
    let fmu = xtask::package::build_fmu(false).unwrap();
    let sweep = Sweep::load(&root().join("sweeps/smoke.toml")).unwrap();
    assert_eq!(sweep.len(), 200);
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    let s = run(&sweep, &whole, &options(None, 2, &fmu)).unwrap();
    assert_eq!((s.runs, s.total_runs), (200, 200));
    assert_eq!(s.periods, 200 * 10_000, "every smoke run lasts 10 s");
    let shards: Vec<PathBuf> = (0..4)
        .map(|k| {
            let d = dir.path().join(format!("shard-{k}"));
            let shard = Shard::new(k, 4).unwrap();
            // One thread for the shards: the rows must not depend on the thread count either.
            let s = run(&sweep, &d, &options(Some(shard), 1, &fmu)).unwrap();
            assert_eq!(s.runs, 50);
            d
        })
        .collect();
    let merged = dir.path().join("merged");
    let m = merge(&shards, &merged).unwrap();
    assert_eq!(m.periods, s.periods);
    let (h1, r1) = read_rows(&whole.join("runs.csv")).unwrap();
    let (h2, r2) = read_rows(&merged.join("runs.csv")).unwrap();
    assert_eq!(h1, h2);
    assert_eq!(r1.len(), 200);
    assert_eq!(r1, r2);
    // Ids first, 0..200 in order; the shards are disjoint round-robin parts.
    let ids: Vec<usize> = r1.iter().map(|r| r[0].parse().unwrap()).collect();
    assert_eq!(ids, (0..200).collect::<Vec<_>>());
    assert_eq!(s.controllers, m.controllers);

    // A missing shard and a repeated shard are refused.
    let err = merge(&shards[..3], &dir.path().join("bad")).unwrap_err();
    assert!(format!("{err:#}").contains("missing"), "{err:#}");
    let repeated = [shards.clone(), vec![shards[1].clone()]].concat();
    let err = merge(&repeated, &dir.path().join("bad")).unwrap_err();
    assert!(format!("{err:#}").contains("appears twice"), "{err:#}");
}

#[test]
fn shard_comes_from_slurm_or_a_kubernetes_indexed_job() {
    let env = |vars: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            vars.iter()
                .find(|(name, _)| *name == k)
                .map(|(_, v)| v.to_string())
        }
    };
    let slurm = env(&[
        ("SLURM_ARRAY_TASK_ID", "7"),
        ("SLURM_ARRAY_TASK_COUNT", "8"),
        ("SLURM_ARRAY_TASK_MIN", "0"),
    ]);
    assert_eq!(
        Shard::from_env(slurm, None).unwrap(),
        Some(Shard::new(7, 8).unwrap())
    );
    // An array numbered 1-8.
    let slurm1 = env(&[
        ("SLURM_ARRAY_TASK_ID", "1"),
        ("SLURM_ARRAY_TASK_COUNT", "8"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
    ]);
    assert_eq!(
        Shard::from_env(slurm1, None).unwrap(),
        Some(Shard::new(0, 8).unwrap())
    );
    let k8s = env(&[("JOB_COMPLETION_INDEX", "3")]);
    assert_eq!(
        Shard::from_env(k8s, Some(4)).unwrap(),
        Some(Shard::new(3, 4).unwrap())
    );
    assert!(Shard::from_env(k8s, None).is_err(), "the count is needed");
    assert!(Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "4")]), Some(4)).is_err());
    assert_eq!(Shard::from_env(env(&[]), Some(4)).unwrap(), None);
    assert!("4/4".parse::<Shard>().is_err());
    assert_eq!("1/4".parse::<Shard>().unwrap(), Shard::new(1, 4).unwrap());
}

#[test]
fn a_sample_is_seeded_per_run_and_covers_its_ranges() {
    let text = |seed: u64| {
        format!(
            "runs = 2000\nseed = {seed}\n[parameters]\ncontroller = [\"lqr\", \"exact-qp\"]\nx1 = {{ min = -0.5, max = 0.5 }}\n"
        )
    };
    let a = Sweep::parse(&text(1)).unwrap();
    let b = Sweep::parse(&text(1)).unwrap();
    let c = Sweep::parse(&text(2)).unwrap();
    let x1 = |s: &Sweep, i: usize| s.values(i)[2].to_string().parse::<f64>().unwrap();
    for i in [0, 1, 999, 1999] {
        assert_eq!(a.values(i), b.values(i));
    }
    assert_ne!(x1(&a, 5), x1(&c, 5));
    // Uniform on [-0.5, 0.5]: mean near 0 (standard error 0.0065), spread near 1/sqrt(12).
    let xs: Vec<f64> = (0..2000).map(|i| x1(&a, 2 * i)).collect();
    assert!(xs.iter().all(|x| (-0.5..=0.5).contains(x)));
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
    assert!(mean.abs() < 0.03, "{mean}");
    assert!((var.sqrt() - 12f64.sqrt().recip()).abs() < 0.02, "{var}");
    // A list of names is crossed with the draws: run 2k is lqr, run 2k + 1 exact-qp, both with
    // draw k's values.
    assert_eq!(a.len(), 4000);
    for i in (0..4000).step_by(2) {
        let (v, w) = (a.values(i), a.values(i + 1));
        assert_eq!(
            (v[0].to_string(), w[0].to_string()),
            ("lqr".into(), "exact-qp".into())
        );
        assert_eq!(v[1..], w[1..]);
    }
}

#[test]
fn sweep_files_name_their_errors() {
    let err = Sweep::parse("[parameters]\nx9 = 1.0\n").unwrap_err();
    assert!(format!("{err:#}").contains("parameters.x9"), "{err:#}");
    let err = Sweep::parse("[parameters]\nx1 = { min = 0.0, max = 1.0 }\n").unwrap_err();
    assert!(format!("{err:#}").contains("needs runs"), "{err:#}");
    let err = Sweep::parse("[parameters]\ncontroller = \"pid\"\n").unwrap_err();
    assert!(format!("{err:#}").contains("unknown controller"), "{err:#}");
}

#[test]
fn a_misspelled_controller_in_a_sweep_file_is_an_error_when_the_file_is_read() {
    // The name sits last in a list of 4, so its first run would come late in the grid.
    let text = "[parameters]\ncontroller = [\"lqr\", \"exact-qp\", \"lqr\", \"lqrr\"]\n\
                x1 = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]\n\
                x2 = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]\n";
    let e = format!(
        "{:#}",
        prnn_cosim::studies::sweep::Sweep::parse(text).unwrap_err()
    );
    assert!(
        e.contains("parameters.controller") && e.contains("lqrr") && e.contains("exact-qp"),
        "{e}"
    );
    let e = format!(
        "{:#}",
        prnn_cosim::studies::sweep::Sweep::parse(
            "[parameters]\nplant = [\"analytic\", \"rapeir\"]\n"
        )
        .unwrap_err()
    );
    assert!(
        e.contains("parameters.plant") && e.contains("rapeir"),
        "{e}"
    );
}

#[test]
fn every_draw_has_its_own_noise_and_every_controller_of_a_draw_the_same() {
    // Nothing is drawn but the noise: the runs of two draws differ only by it.
    let text = "runs = 3\nseed = 4\n[parameters]\ncontroller = [\"lqr\", \"lqr-dob\"]\nnoise_x1 = 0.01\nnoise_x2 = 0.1\nstop_time = 2.0\n";
    let sw = Sweep::parse(text).unwrap();
    let seeds: Vec<u64> = (0..sw.len())
        .map(|i| sw.scenario(i).unwrap().2.measurement.seed)
        .collect();
    assert_eq!(seeds[0], seeds[1], "the two controllers of draw 0");
    assert_ne!(seeds[0], seeds[2], "draws 0 and 1");
    let ids: Vec<usize> = (0..sw.len()).collect();
    let runs = prnn_cosim::studies::sweep::run_ids(&sw, &ids, None, Some(1), None).unwrap();
    let again = prnn_cosim::studies::sweep::run_ids(&sw, &ids, None, Some(2), None).unwrap();
    let effort: Vec<f64> = runs.iter().map(|(_, o)| o.integral_u2).collect();
    assert_ne!(
        effort[0], effort[2],
        "lqr's runs of draws 0 and 1 saw the same noise"
    );
    assert_ne!(effort[2], effort[4]);
    for (a, b) in runs.iter().zip(&again) {
        // Debug text: NaN figures (no RMS after 5 s in a 2 s run) compare equal as text.
        assert_eq!(
            format!("{:?}", a.1),
            format!("{:?}", b.1),
            "a run depends on the threads"
        );
    }
}
