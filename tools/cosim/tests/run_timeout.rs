//! A sweep with `--run-timeout` (`Options::run_timeout`): a run that takes longer than the limit
//! is a row with its reason and no figures, counted as failed, and the sweep goes on; every run
//! within the limit has the figures it has without one (runs then go one by one instead of in
//! lockstep pairs, which give the same bits). A run that never returns is found by the watchdog.

use prnn_cosim::studies::sweep::{self, read_rows, watch, Options, Sweep, FAILURE};
use std::sync::atomic::AtomicBool;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// LQR on the analytic plant, four initial angles, runs of 2 s and of 20,000 s (2 * 10^7
/// periods: minutes, far past any limit below).
const SWEEP: &str = r#"
description = "run timeout"
[parameters]
controller = "lqr"
plant = "analytic"
x1 = [-0.2, -0.1, 0.1, 0.2]
stop_time = [2.0, 20000.0]
"#;

fn options(run_timeout: Option<Duration>) -> Options {
    Options {
        threads: Some(2),
        shard: None,
        fmu: None,
        progress: false,
        resume: false,
        run_timeout,
    }
}

#[test]
fn a_run_longer_than_the_limit_is_recorded_as_failed_and_the_sweep_goes_on() {
    let sw = Sweep::parse(SWEEP).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let started = Instant::now();
    let limit = Duration::from_millis(300);
    let summary = sweep::run(&sw, dir.path(), &options(Some(limit))).unwrap();
    // Four long runs end at their limit, two at a time.
    assert!(
        started.elapsed() < Duration::from_secs(30),
        "{:?}",
        started.elapsed()
    );
    assert_eq!((summary.runs, summary.failed), (8, 4));
    assert_eq!(summary.controllers["lqr"].failed, 4);
    let (header, rows) = read_rows(&dir.path().join("runs.csv")).unwrap();
    let col = |name: &str| header.iter().position(|c| c == name).unwrap();
    let (stop, fell, failure) = (col("stop_time"), col("fell"), col(FAILURE));
    for r in &rows {
        let long = r[stop].parse::<f64>().unwrap() > 1000.0;
        if long {
            assert!(
                r[failure].contains("ran longer than the run timeout of 0.3 s"),
                "{r:?}"
            );
            assert_eq!(r[fell], "", "a failed run has no figures: {r:?}");
        } else {
            assert_eq!(r[failure], "", "{r:?}");
            assert_eq!(r[fell], "false", "{r:?}");
        }
    }
    // The runs within the limit have the rows of a sweep of them alone without a limit.
    let short = Sweep::parse(&SWEEP.replace("[2.0, 20000.0]", "2.0")).unwrap();
    let plain = tempfile::tempdir().unwrap();
    sweep::run(&short, plain.path(), &options(None)).unwrap();
    let (_, expected) = read_rows(&plain.path().join("runs.csv")).unwrap();
    let got: Vec<Vec<String>> = rows
        .iter()
        .filter(|r| r[failure].is_empty())
        .map(|r| {
            let mut r = r.clone();
            r.remove(0);
            r
        })
        .collect();
    let expected: Vec<Vec<String>> = expected
        .into_iter()
        .map(|mut r| {
            r.remove(0);
            r
        })
        .collect();
    assert_eq!(got, expected);
}

#[test]
fn the_watchdog_names_a_run_that_does_not_end_and_no_other() {
    let in_flight = Mutex::new(std::collections::BTreeMap::new());
    let done = AtomicBool::new(false);
    let hung = Mutex::new(Vec::new());
    in_flight.lock().unwrap().insert(3, Instant::now());
    in_flight
        .lock()
        .unwrap()
        .insert(7, Instant::now() - Duration::from_secs(5));
    std::thread::scope(|s| {
        s.spawn(|| {
            watch(&in_flight, &done, Duration::from_secs(2), &|id, after| {
                hung.lock().unwrap().push((id, after));
            })
        });
    });
    let hung = hung.into_inner().unwrap();
    assert_eq!(hung.len(), 1);
    assert_eq!(hung[0].0, 7);
    assert!(hung[0].1 >= Duration::from_secs(5));
    // Runs that end in time are never named: the watch ends when the sweep does.
    let in_flight = Mutex::new(std::collections::BTreeMap::from([(1, Instant::now())]));
    let done = AtomicBool::new(false);
    std::thread::scope(|s| {
        s.spawn(|| {
            watch(&in_flight, &done, Duration::from_secs(1), &|id, _| {
                panic!("run {id} named")
            })
        });
        std::thread::sleep(Duration::from_millis(200));
        in_flight.lock().unwrap().clear();
        std::thread::sleep(Duration::from_millis(1200));
        done.store(true, std::sync::atomic::Ordering::Relaxed);
    });
}
