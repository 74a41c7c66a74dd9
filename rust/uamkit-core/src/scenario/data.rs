//! A scenario as data: a TOML value tree (the tables and keys of a scenario file), e.g.
//! converted from a Python dict, deserialised and validated without TOML text
//! ([`Scenario::from_value`]); [`Scenario::from_data`] names the field of a value of the
//! wrong type or an unknown key, for data that never was text.

use serde::Deserialize;

use super::overrides::literal;
use super::{check_kept, unknown_key_at, Scenario};
use crate::{Error, Result};

impl Scenario {
    /// Deserialises and validates a scenario from a TOML value tree (the tables and keys
    /// of a scenario file): the checks of [`Scenario::from_toml`] without the text. A
    /// value of the wrong type or an unknown key is an [`Error::Parse`] with serde's
    /// message (no line: there is no text).
    pub fn from_value(root: toml::Value) -> Result<Scenario> {
        let sc = match Scenario::deserialize(root.clone()) {
            Ok(sc) => sc,
            // A fixed-length array given too many elements: the reader of a text drops
            // them and `check_kept` names the field; a value tree is refused by serde
            // itself, so that error is the text's (a rare error path, the one message).
            Err(e) if e.message().contains("expected fewer elements") => {
                let text = toml::to_string(&root).map_err(|e| Error::Parse(e.to_string()))?;
                return Self::from_toml(&text);
            }
            Err(e) => return Err(Error::Parse(e.message().trim().replace('\n', " "))),
        };
        let kept = toml::Value::try_from(&sc).map_err(|e| Error::Parse(e.to_string()))?;
        check_kept(&root, &kept, "")?;
        sc.validate()?;
        Ok(sc)
    }

    /// [`Scenario::from_value`] for data given as data (a Python dict): a value of the
    /// wrong type is an error naming its dotted field and value, an unknown key an
    /// unknown `scenario key` naming its path and the known keys (as for overrides), not
    /// a line of a text the user never saw.
    pub fn from_data(root: toml::Value) -> Result<Scenario> {
        match Self::from_value(root.clone()) {
            Err(Error::Parse(msg)) => Err(locate(&root).unwrap_or(Error::Parse(msg))),
            other => other,
        }
    }
}

/// The error of `root` named by its field: `root` written as TOML (tables as `[a.b]`
/// headers, arrays of tables as `[[a.b]]`, one `key = value` a line) and read back gives
/// the error's position, whose line's key under its header is the field.
fn locate(root: &toml::Value) -> Option<Error> {
    let text = toml::to_string(root).ok()?;
    let e = toml::from_str::<Scenario>(&text).err()?;
    let msg = e.message().trim().replace('\n', " ");
    let span = e.span()?;
    let at = unknown_key_at(&text, &span, &msg).unwrap_or(span.start);
    let path = path_at(&text, at.min(text.len()))?;
    if let Some(rest) = msg.strip_prefix("unknown field `") {
        let known = rest
            .split_once("expected one of ")
            .map_or("", |(_, k)| k)
            .replace('`', "");
        return Some(Error::Unknown {
            kind: "scenario key".into(),
            name: path,
            known,
        });
    }
    let value = value_at(root, &path).map_or_else(|| "(missing)".into(), literal);
    Some(Error::invalid(
        path,
        value,
        format!("a value of the field's type ({msg})"),
    ))
}

/// The dotted path (`plant.body_mass`, `arm.dh[1].a`) of the key on the line holding
/// byte `at` of `text`, a TOML text as `toml::to_string` writes it; `None` off any key.
fn path_at(text: &str, at: usize) -> Option<String> {
    let mut header = String::new();
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let body = line.trim();
        if let Some(name) = body.strip_prefix("[[").and_then(|b| b.strip_suffix("]]")) {
            let n = counts.entry(name.to_string()).or_insert(0);
            header = format!("{name}[{n}]");
            *n += 1;
        } else if let Some(name) = body.strip_prefix('[').and_then(|b| b.strip_suffix(']')) {
            header = name.to_string();
        }
        if at < offset + line.len() {
            let key = body
                .split_once('=')
                .map(|(k, _)| k.trim().trim_matches('"').to_string())
                .filter(|k| !k.starts_with('['))?;
            return Some(if header.is_empty() {
                key
            } else {
                format!("{header}.{key}")
            });
        }
        offset += line.len();
    }
    None
}

/// The value of `root` at the dotted `path` (with `[i]` indices), if there is one.
fn value_at<'a>(root: &'a toml::Value, path: &str) -> Option<&'a toml::Value> {
    let mut node = root;
    for part in path.split('.') {
        let (name, indices) = super::overrides::split_indices(part)?;
        node = node.as_table()?.get(name)?;
        for i in indices {
            node = node.as_array()?.get(i)?;
        }
    }
    Some(node)
}
