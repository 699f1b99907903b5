//! An FMU's `documentation/index.html`: the model's own sections (equations, semantics) and the
//! variables (from the table).

use fmi_export::{Causality, CoSimModel, VarType, Variability};

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map(number).unwrap_or_default()
}

/// A number as the parameter table shows it: plain in [1e-3, 1e4), else in exponent form.
fn number(v: f64) -> String {
    if v == 0.0 || (1e-3..1e4).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// The table of the parameters of model `M`, in Markdown, from its variable table:
/// name, description, start value, the range the FMU enforces (inclusive, as declared in the
/// modelDescription.xml) or the enumeration's items, and the unit. PrnnAbc's README (fmu/prnn-abc-fmu/README.md) carries exactly
/// this text (a test checks it); `cargo run -p prnn-abc-xml --example parameter-table` prints it.
pub fn parameter_table_markdown<M: CoSimModel>() -> String {
    let mut out = String::from(
        "| name | meaning | default | range (inclusive) | unit | when |\n|---|---|---|---|---|---|\n",
    );
    for v in M::variables()
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        let start = M::start_value(v).unwrap_or(f64::NAN);
        let (default, range) = match v.var_type {
            VarType::Enumeration(e) => {
                let name_of = |value: i64| {
                    e.item(value).map_or_else(
                        || value.to_string(),
                        |i| format!("{} ({})", i.value, i.name),
                    )
                };
                let items: Vec<String> = e.items.iter().map(|i| name_of(i.value.into())).collect();
                (name_of(start as i64), items.join(", "))
            }
            _ => {
                let bound = |b: Option<f64>| b.map_or_else(|| "-".into(), number);
                (
                    number(start),
                    format!("[{}, {}]", bound(v.min), bound(v.max)),
                )
            }
        };
        let when = match v.variability {
            Variability::Tunable => "between steps",
            _ => "before initialization",
        };
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} |\n",
            v.name,
            v.description.replace('|', "\\|"),
            default,
            range,
            v.unit.unwrap_or("-"),
            when
        ));
    }
    out
}

/// The HTML documentation of model `M`: a generated header, the model's own sections
/// ([`CoSimModel::documentation_html`]) and the variable table generated from its table.
pub fn index_html<M: CoSimModel>() -> String {
    let mut rows = String::new();
    for v in M::variables() {
        let causality = match v.causality {
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Parameter => "parameter",
            Causality::Independent => "independent",
        };
        let variability = match v.variability {
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Continuous => "continuous",
        };
        let ty = match v.var_type {
            VarType::Real => "Real (Float64)".to_string(),
            VarType::Integer => "Integer (Int32)".to_string(),
            VarType::Enumeration(e) => format!(
                "Enumeration {}: {}",
                e.name,
                e.items
                    .iter()
                    .map(|i| format!("{} = {}", i.value, i.name))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{} {}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(v.name),
            v.vr,
            ty,
            causality,
            variability,
            escape(v.unit.unwrap_or("")),
            fmt_opt(M::start_value(v)),
            fmt_opt(v.min),
            fmt_opt(v.max),
            escape(v.description),
        ));
    }
    format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head><meta charset="utf-8"><title>{id}</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}}
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px;font-size:90%}}
pre{{background:#f6f6f6;padding:0.5em}}</style></head>
<body>
<h1>{id}</h1>
<p>{desc}. FMI 2.0 and FMI 3.0 Co-Simulation from one variable table; GUID and instantiation token
<code>{guid}</code>.</p>

{sections}
<h2>Variables</h2>
<table>
<tr><th>name</th><th>vr</th><th>type</th><th>causality, variability</th><th>unit</th><th>start</th><th>min</th><th>max</th><th>description</th></tr>
{rows}</table>
</body>
</html>
"#,
        id = M::INFO.model_identifier,
        desc = escape(M::INFO.description),
        guid = M::guid(),
        sections = M::documentation_html(),
        rows = rows
    )
}
