//! The catalogue tables of `docs/controllers.md`, written from a registry's kinds: one
//! section per controller kind, one row per gain with its kind, default, unit, accepted
//! range (the rule with the magnitude cap), tuning range and scale, and doc. No
//! allocation: the text goes to any [`core::fmt::Write`] (a `String`, a fixed buffer).
//!
//! `cargo run -p uamkit-control --example catalogue` prints both tables (the flight
//! controllers', [`crate::registry::KINDS`], and the arm controllers',
//! [`crate::arm::KINDS`]); a test compares them with the doc.

use core::fmt::{self, Write};

use crate::catalogue::{Bound, GainKind, GainSpec, Value, MAX_GAIN};
use crate::registry::ControllerKind;

/// A number as the table prints it (`1e6` for the cap).
struct Num(f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0 == MAX_GAIN {
            f.write_str("1e6")
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// The table of `kinds`, section by section (`### `name` (code c, label)`).
pub fn write_catalogue(out: &mut impl Write, kinds: &[ControllerKind]) -> fmt::Result {
    for k in kinds {
        write!(
            out,
            "### `{}` (code {}, {})\n\n{}\n\n",
            k.name, k.code, k.label, k.title
        )?;
        out.write_str("| gain | kind | default | unit | accepted | tuning | meaning |\n")?;
        out.write_str("|---|---|---|---|---|---|---|\n")?;
        for g in k.gains {
            write_row(out, g)?;
        }
        out.write_char('\n')?;
    }
    Ok(())
}

/// One gain's row.
fn write_row(out: &mut impl Write, g: &GainSpec) -> fmt::Result {
    write!(out, "| `{}` | {} | `", g.name, g.kind.name())?;
    match g.default {
        Value::Float(x) => write!(out, "{x}")?,
        Value::Vector3(a) => write!(out, "[{}, {}, {}]", a[0], a[1], a[2])?,
        Value::Switch(b) => write!(out, "{b}")?,
        Value::Choice(i) => write!(out, "\"{}\"", g.choices[i])?,
    }
    write!(out, "` | {} | ", g.unit)?;
    match g.kind {
        GainKind::Choice => {
            for (i, c) in g.choices.iter().enumerate() {
                let sep = if i == 0 { "" } else { ", " };
                write!(out, "{sep}\"{c}\"")?;
            }
        }
        GainKind::Switch => out.write_str("true, false")?,
        GainKind::Float | GainKind::Vector3 => write_range(out, g.rule.min(), g.rule.max())?,
    }
    out.write_str(" | ")?;
    if matches!(g.kind, GainKind::Float | GainKind::Vector3) {
        write!(out, "{} {}–{}", g.scale.name(), g.low, g.high)?;
        if !g.tuned {
            out.write_str(" (not by default)")?;
        }
    } else {
        out.write_str("not tuned")?;
    }
    out.write_str(" | ")?;
    // The doc, with `|` escaped for the table.
    for (i, part) in g.doc.split('|').enumerate() {
        if i > 0 {
            out.write_str("\\|")?;
        }
        out.write_str(part)?;
    }
    out.write_str(" |\n")
}

/// `(lo, hi]` and friends; `any` without bounds.
fn write_range(out: &mut impl Write, lo: Option<Bound>, hi: Option<Bound>) -> fmt::Result {
    match (lo, hi) {
        (Some(a), Some(b)) => write!(
            out,
            "{}{}, {}{}",
            if a.exclusive { "(" } else { "[" },
            Num(a.value),
            Num(b.value),
            if b.exclusive { ")" } else { "]" }
        ),
        _ => out.write_str("any"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::String;

    /// The text of `doc` between the markers `<!-- {name}: begin -->` and
    /// `<!-- {name}: end -->`.
    fn block<'a>(doc: &'a str, name: &str) -> &'a str {
        let begin = std::format!("<!-- {name}: begin -->\n");
        let end = std::format!("<!-- {name}: end -->");
        let a = doc.find(&begin).expect("the begin marker") + begin.len();
        let b = doc.find(&end).expect("the end marker");
        &doc[a..b]
    }

    fn table(kinds: &[ControllerKind]) -> String {
        let mut s = String::new();
        write_catalogue(&mut s, kinds).unwrap();
        s
    }

    #[test]
    fn the_docs_tables_are_the_catalogue() {
        let doc = include_str!("../../../docs/controllers.md");
        let hint = "docs/controllers.md is out of date: regenerate the catalogue tables with \
                    `cargo run -p uamkit-control --example catalogue`";
        assert_eq!(
            block(doc, "catalogue"),
            table(crate::registry::KINDS),
            "{hint}"
        );
        assert_eq!(
            block(doc, "arm catalogue"),
            table(crate::arm::KINDS),
            "{hint}"
        );
    }

    #[test]
    fn a_row_states_the_rule_the_range_and_escapes_the_doc() {
        let t = table(crate::arm::KINDS);
        assert!(t.contains(
            "| `k_p` | float | `12.8` | N·m/rad | (0, 1e6] | log 1.28–128 | `K_p`: joint \
             stiffness, N·m/rad (torque per rad of `θ_r − θ_m`). |\n"
        ));
        assert!(t.contains("| `zeta` | float | `1` | 1 | [0, 1e6] | linear 0.3–2 |"));
        assert!(
            t.contains("| `gravity_compensation` | switch | `true` |  | true, false | not tuned |")
        );
        let mut s = String::new();
        let spec = GainSpec {
            doc: "a | b",
            ..crate::PidGains::GAINS[8]
        };
        write_row(&mut s, &spec).unwrap();
        assert_eq!(
            s,
            "| `tilt_max` | float | `0.7853981633974483` | rad | (0, 1.5707963267948966) | \
             linear 0.1–1.5 (not by default) | a \\| b |\n"
        );
        let mut s = String::new();
        write_row(&mut s, &crate::ProposedGains::GAINS[12]).unwrap();
        assert!(
            s.contains("| \"output-first\", \"advance-first\" | not tuned |"),
            "{s}"
        );
    }
}
