//! The installed program against the mistakes and accidents of a long working day: a sweep
//! killed at random moments and resumed (also as a requeued Slurm array task) gives the same
//! `runs.csv` byte for byte as an uninterrupted one; the merge refuses shards of other sweeps,
//! unfinished shards, torn rows and an output that is one of its inputs; a shard count without
//! an index is an error; a closed stdout ends the program quietly; SIGINT and SIGTERM end it
//! with "interrupted" and status 130, the finished runs kept for --resume.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

fn program() -> Command {
    Command::new(env!("CARGO_BIN_EXE_prnn-cosim"))
}

/// A sweep of baselines only (no FMU needed) of `runs` runs of 10 s: about 60 ms each for the
/// MPC, so that a kill finds it under way.
fn sweep_file(dir: &Path, description: &str, x1: &[f64]) -> PathBuf {
    let values: Vec<String> = x1.iter().map(|v| format!("{v:?}")).collect();
    let text = format!(
        "description = \"{description}\"\n[parameters]\ncontroller = [\"mpc\", \"lqr\"]\nplant = \"analytic\"\nx1 = [{}]\nstop_time = 10.0\n",
        values.join(", ")
    );
    let path = dir.join(format!("{description}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn grid(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| -0.3 + 0.6 * i as f64 / (n - 1) as f64)
        .collect()
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = program();
    c.args(["sweep"])
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(["--threads", "1"])
        .args(extra)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX");
    c
}

fn ok(mut c: Command) -> Output {
    let o = c.output().unwrap();
    assert!(
        o.status.success(),
        "{:?} failed: {}",
        c,
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn fails(mut c: Command) -> String {
    let o = c.output().unwrap();
    assert!(!o.status.success(), "{c:?} succeeded");
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

/// Runs `command` with `--resume`, killing it with SIGKILL after each of `delays` (ms) in turn
/// while it is still running, then lets a last resume finish. The number of kills that hit a
/// running sweep.
#[cfg(unix)]
fn killed_and_resumed(make: impl Fn() -> Command, delays: &[u64]) -> usize {
    let mut hits = 0;
    for &ms in delays {
        let mut child = make()
            .arg("--resume")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(ms));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            hits += 1;
        }
        child.wait().unwrap();
    }
    let mut last = make();
    last.arg("--resume");
    ok(last);
    hits
}

/// Runs `c` to success; its wall time in ms.
fn timed(c: Command) -> u64 {
    let t = std::time::Instant::now();
    ok(c);
    t.elapsed().as_millis() as u64
}

/// `n` pseudo-random kill moments in ms (a fixed-seed LCG: the same on every run), each between
/// 5 % and 9 % of `whole` ms, the time of an uninterrupted run: every kill finds the run under
/// way (together they stop it before about 54 % of its work on any machine, in any profile,
/// even if the tests beside it end and the machine is twice as fast for it),
/// and each lets it finish some runs.
fn moments(seed: u64, n: usize, whole: u64) -> Vec<u64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            whole * (5 + (s >> 33) % 5) / 100
        })
        .collect()
}

#[test]
#[cfg(unix)]
fn a_sweep_killed_at_random_moments_and_resumed_gives_the_same_rows_byte_for_byte() {
    let d = tempfile::tempdir().unwrap();
    let file = sweep_file(d.path(), "kill", &grid(40));
    let whole = d.path().join("whole");
    let ms = timed(sweep(&file, &whole, &[]));
    let resumed = d.path().join("resumed");
    let hits = killed_and_resumed(|| sweep(&file, &resumed, &[]), &moments(7, 6, ms));
    assert!(hits >= 4, "only {hits} of 6 kills found the sweep running");
    assert_eq!(
        std::fs::read(whole.join("runs.csv")).unwrap(),
        std::fs::read(resumed.join("runs.csv")).unwrap(),
        "the resumed sweep's rows differ"
    );
    assert!(!resumed.join("runs.partial.csv").exists());
}

#[test]
#[cfg(unix)]
fn a_requeued_slurm_array_task_finishes_its_shard_as_one_run_would() {
    let d = tempfile::tempdir().unwrap();
    let file = sweep_file(d.path(), "slurm", &grid(40));
    let task = |out: &Path| {
        let mut c = sweep(&file, out, &[]);
        c.env("SLURM_ARRAY_TASK_ID", "1")
            .env("SLURM_ARRAY_TASK_COUNT", "3");
        c
    };
    let whole = d.path().join("whole");
    let ms = timed(task(&whole));
    let requeued = d.path().join("requeued");
    let hits = killed_and_resumed(|| task(&requeued), &moments(11, 3, ms));
    assert!(hits >= 2, "only {hits} of 3 kills found the task running");
    assert_eq!(
        std::fs::read(whole.join("runs.csv")).unwrap(),
        std::fs::read(requeued.join("runs.csv")).unwrap()
    );
    let summary = std::fs::read_to_string(requeued.join("summary.json")).unwrap();
    assert!(
        summary.contains("\"index\": 1") && summary.contains("\"count\": 3"),
        "{summary}"
    );
}

#[test]
#[cfg(unix)]
fn an_interrupted_sweep_is_not_run_over_without_resume_and_a_torn_last_row_is_run_again() {
    let d = tempfile::tempdir().unwrap();
    let file = sweep_file(d.path(), "torn", &grid(4));
    let whole = d.path().join("whole");
    ok(sweep(&file, &whole, &[]));
    // An interrupted run: the header line, three whole rows and a torn fourth.
    let out = d.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let csv = std::fs::read_to_string(whole.join("runs.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let summary = std::fs::read_to_string(whole.join("summary.json")).unwrap();
    let hash = summary
        .split("\"sweep_hash\": \"")
        .nth(1)
        .and_then(|s| s.get(..16))
        .expect("a sweep hash in the summary");
    let partial = format!(
        "# prnn-cosim sweep {hash} shard all\n{}\n{}\n{}\n{}\n{}",
        lines[0],
        lines[1],
        lines[2],
        lines[3],
        &lines[4][..lines[4].len() / 2]
    );
    std::fs::write(out.join("runs.partial.csv"), &partial).unwrap();
    let m = fails(sweep(&file, &out, &[]));
    assert!(
        m.contains("an interrupted run of this sweep is here (3 runs done): pass --resume"),
        "{m}"
    );
    let o = ok(sweep(&file, &out, &["--resume"]));
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(
        said.contains("resuming: 3 of 8 runs were done, 5 to run"),
        "{said}"
    );
    assert_eq!(std::fs::read_to_string(out.join("runs.csv")).unwrap(), csv);
    // A partial file of another sweep is refused.
    let other = sweep_file(d.path(), "other", &grid(5));
    std::fs::write(out.join("runs.partial.csv"), &partial).unwrap();
    let m = fails(sweep(&other, &out, &["--resume"]));
    assert!(m.contains("the rows of another sweep or shard"), "{m}");
}

#[test]
fn shards_without_an_index_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    let file = sweep_file(d.path(), "shards", &grid(2));
    let m = fails(sweep(&file, &d.path().join("out"), &["--shards", "3"]));
    assert!(m.contains("--shards 3 without a shard index"), "{m}");
    assert!(!d.path().join("out").join("runs.csv").exists());
}

#[test]
fn the_merge_refuses_shards_of_another_sweep_unfinished_shards_torn_rows_and_an_input_as_output() {
    let d = tempfile::tempdir().unwrap();
    let a = sweep_file(d.path(), "a", &grid(3));
    let b = sweep_file(d.path(), "b", &grid(3));
    let part = |file: &Path, k: usize| {
        let out = d.path().join(format!(
            "{}-{k}",
            file.file_stem().unwrap().to_string_lossy()
        ));
        ok(sweep(file, &out, &["--shard", &format!("{k}/2")]));
        out
    };
    let (a0, a1, b1) = (part(&a, 0), part(&a, 1), part(&b, 1));
    let merge = |dirs: &[&Path], out: &Path| {
        let mut c = program();
        c.arg("sweep-merge").args(dirs).arg("--out").arg(out);
        c
    };
    ok(merge(&[&a0, &a1], &d.path().join("merged")));
    let m = fails(merge(&[&a0, &b1], &d.path().join("mixed")));
    assert!(m.contains("a shard of another sweep"), "{m}");
    let m = fails(merge(&[&a0, &a1], &a0));
    assert!(m.contains("is one of the shards being merged"), "{m}");
    // A torn row in a shard's runs.csv.
    let csv = std::fs::read_to_string(a1.join("runs.csv")).unwrap();
    std::fs::write(a1.join("runs.csv"), &csv[..csv.len() - 40]).unwrap();
    let m = fails(merge(&[&a0, &a1], &d.path().join("torn")));
    assert!(
        m.contains("is torn or has other columns than the header"),
        "{m}"
    );
    std::fs::write(a1.join("runs.csv"), &csv).unwrap();
    // An unfinished shard.
    std::fs::write(a1.join("runs.partial.csv"), "").unwrap();
    let m = fails(merge(&[&a0, &a1], &d.path().join("unfinished")));
    assert!(m.contains("this shard is not finished"), "{m}");
}

#[test]
#[cfg(unix)]
fn a_closed_stdout_ends_the_program_quietly() {
    let d = tempfile::tempdir().unwrap();
    let file = sweep_file(d.path(), "pipe", &grid(2));
    let mut child = sweep(&file, &d.path().join("out"), &[])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The reader is gone before the summary is printed (as `| head` leaves it).
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        !stderr.contains("panicked") && !stderr.contains("Broken pipe"),
        "{stderr}"
    );
    assert_ne!(o.status.code(), Some(101), "{stderr}");
    // The sweep itself is whole.
    assert!(d.path().join("out/runs.csv").exists());
}

#[test]
#[cfg(unix)]
fn an_interrupted_sweep_says_so_keeps_its_finished_runs_and_resumes_to_the_same_rows() {
    let d = tempfile::tempdir().unwrap();
    let file = sweep_file(d.path(), "sigint", &grid(40));
    let whole = d.path().join("whole");
    let ms = timed(sweep(&file, &whole, &[]));
    for signal in ["INT", "TERM"] {
        let out = d.path().join(format!("out-{signal}"));
        let child = sweep(&file, &out, &[])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // A third of the way: under way on any machine, in any profile.
        std::thread::sleep(Duration::from_millis(ms / 3));
        let sent = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success());
        let o = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(130), "SIG{signal}: {stderr}");
        assert!(stderr.contains("interrupted"), "SIG{signal}: {stderr}");
        assert!(
            !out.join("runs.csv").exists(),
            "a runs.csv after SIG{signal}"
        );
        assert!(out.join("runs.partial.csv").exists());
        ok(sweep(&file, &out, &["--resume"]));
        assert_eq!(
            std::fs::read(whole.join("runs.csv")).unwrap(),
            std::fs::read(out.join("runs.csv")).unwrap()
        );
    }
}

#[test]
fn a_sweep_with_runs_past_the_run_timeout_writes_them_as_failed_and_exits_with_1() {
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("long.toml");
    std::fs::write(
        &file,
        "description = \"long\"\n[parameters]\ncontroller = \"lqr\"\nplant = \"analytic\"\nstop_time = [1.0, 20000.0]\n",
    )
    .unwrap();
    let out = d.path().join("out");
    let m = fails(sweep(&file, &out, &["--run-timeout", "0.3"]));
    assert!(m.contains("1 of 2 runs failed"), "{m}");
    let rows = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert!(
        rows.contains("ran longer than the run timeout of 0.3 s"),
        "{rows}"
    );
    assert!(!out.join("runs.partial.csv").exists());
    let m = fails(sweep(&file, &out, &["--run-timeout", "0"]));
    assert!(m.contains("give a duration in s above 0"), "{m}");
}

#[test]
fn import_limits_are_options_of_the_command_line() {
    let d = tempfile::tempdir().unwrap();
    // An archive of five entries: within the default limits it fails later, for want of a
    // model description.
    let fmu = d.path().join("five.fmu");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&fmu).unwrap());
    for i in 0..5 {
        zip.start_file(
            format!("resources/{i}.txt"),
            zip::write::SimpleFileOptions::default(),
        )
        .unwrap();
        std::io::Write::write_all(&mut zip, b"x").unwrap();
    }
    zip.finish().unwrap();
    let input = d.path().join("in.csv");
    std::fs::write(&input, "time,u\n0,0\n1,0\n").unwrap();
    let open_loop = |limits: &[&str]| {
        let mut c = program();
        c.args(limits)
            .arg("open-loop")
            .arg(&fmu)
            .arg("--input")
            .arg(&input)
            .arg("--output")
            .arg(d.path().join("out.csv"));
        c
    };
    let m = fails(open_loop(&[]));
    assert!(m.contains("has no modelDescription.xml"), "{m}");
    let m = fails(open_loop(&["--import-limit", "max_entries=3"]));
    assert!(m.contains("5 entries, more than the limit of 3"), "{m}");
    let m = fails(open_loop(&["--import-limit", "max_entrys=3"]));
    assert!(
        m.contains("no field max_entrys; the fields are max_unpacked_bytes"),
        "{m}"
    );
}
