//! The citation ledger: every number of the headline and the claims, recorded with the datum
//! of the report's data it prints (`citations.json`), and the format numbers print in.

use serde::Serialize;

/// One number of the prose and the datum it shows.
#[derive(Debug, Clone, Serialize)]
pub struct Citation {
    /// The text as printed.
    pub text: String,
    /// The file in the report folder.
    pub file: String,
    /// The datum in the file: `key=value` selectors and field names, `/`-separated.
    pub path: String,
    /// How it is printed: `sig3` ([`fmt_num`]), `pct0` / `pct1` (100 x the value, 0 or 1
    /// decimals), `int`.
    pub format: String,
}

/// A number for a table: 3 significant digits, `inf`, or `-` for undefined.
pub fn fmt_num(v: f64) -> String {
    if v.is_nan() {
        "-".into()
    } else if v.is_infinite() {
        "inf".into()
    } else if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-3 {
        format!("{v:.2e}")
    } else {
        let digits = (2 - v.abs().log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    }
}

pub(super) use fmt_num as f;

/// The numbers of the headline and the claims, each recorded with its source.
#[derive(Default)]
pub(super) struct Cites(pub(super) Vec<Citation>);

impl Cites {
    fn cite(&mut self, text: String, file: &str, path: String, format: &str) -> String {
        self.0.push(Citation {
            text: text.clone(),
            file: file.into(),
            path,
            format: format.into(),
        });
        text
    }
    /// `v` as [`fmt_num`] prints it.
    pub(super) fn num(&mut self, v: f64, file: &str, path: String) -> String {
        self.cite(f(v), file, path, "sig3")
    }
    /// `100 v` with `decimals` decimals.
    pub(super) fn pct(&mut self, v: f64, decimals: usize, file: &str, path: String) -> String {
        let text = format!("{:.decimals$}", 100.0 * v);
        self.cite(
            text,
            file,
            path,
            if decimals == 0 { "pct0" } else { "pct1" },
        )
    }
    pub(super) fn int(&mut self, v: usize, file: &str, path: String) -> String {
        self.cite(v.to_string(), file, path, "int")
    }
}

/// The path of a datum in `robustness.json`.
pub(super) fn stats_path(sample: &str, c: &str, field: &str) -> String {
    format!("name={sample}/controllers/controller={c}/{field}")
}

/// The path of a datum in `results.json`.
pub(super) fn result_path(s: &str, c: &str, p: &str, field: &str) -> String {
    format!("scenario={s}/controller={c}/plant={p}/{field}")
}

/// The path of a datum in `roa.json`.
pub(super) fn roa_path(c: &str, e: f64, d: f64, field: &str) -> String {
    format!("controller={c}/model_error={e:?}/disturbance={d:?}/{field}")
}
