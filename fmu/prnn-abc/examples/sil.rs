//! The closed loops of `prnn_abc::sil` on the host, printed as the firmware prints them (`case
//! NAME`, then one line of C99 hex floats per sample): the software-in-the-loop side of the
//! comparison with the firmware in QEMU (`tests/python/test_firmware.py`).
//!
//! `cargo run --release -p prnn-abc --example sil [CASE]` prints every case, or the one named.

use prnn_abc::sil::{self, Case};
use std::fmt::Write as _;
use std::io::Write as _;

fn main() -> std::process::ExitCode {
    let cases: Vec<Case> = match std::env::args().nth(1) {
        None => Case::ALL.to_vec(),
        Some(name) => match Case::from_name(&name) {
            Some(case) => vec![case],
            None => {
                let names: Vec<&str> = Case::ALL.iter().map(|c| c.name()).collect();
                eprintln!("error: no case {name:?} (cases: {})", names.join(", "));
                return std::process::ExitCode::FAILURE;
            }
        },
    };
    let mut text = String::new();
    for case in cases {
        let _ = writeln!(text, "case {}", case.name());
        sil::run(case, |record| {
            let _ = sil::write_record(&mut text, record);
        });
    }
    if std::io::stdout().write_all(text.as_bytes()).is_err() {
        return std::process::ExitCode::FAILURE;
    }
    std::process::ExitCode::SUCCESS
}
