//! Tracker registry: names, construction from an optional TOML configuration, and the
//! parameter listing that `crowdsort track --help` prints.

use std::str::FromStr;

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::Tracker;
use super::bytetrack::{ByteTrack, ByteTrackConfig};
use super::deepsort::{DeepSort, DeepSortConfig};
use super::ocsort::{OcSort, OcSortConfig};
use super::sort::{Sort, SortConfig};
use super::strongsort::{StrongSort, StrongSortConfig};
use crate::compute::SharedBackend;
use crate::{Error, Result};

/// The trackers crowdsort provides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TrackerKind {
    /// SORT (Bewley et al. 2016).
    Sort,
    /// DeepSORT (Wojke et al. 2017).
    DeepSort,
    /// ByteTrack (Zhang et al. 2022).
    ByteTrack,
    /// OC-SORT (Cao et al. 2023).
    OcSort,
    /// StrongSORT (Du et al. 2023).
    StrongSort,
}

impl TrackerKind {
    /// Every tracker, in a fixed order.
    pub const ALL: [TrackerKind; 5] = [
        TrackerKind::Sort,
        TrackerKind::DeepSort,
        TrackerKind::ByteTrack,
        TrackerKind::OcSort,
        TrackerKind::StrongSort,
    ];

    /// The command-line name, e.g. `bytetrack`.
    pub fn name(self) -> &'static str {
        match self {
            TrackerKind::Sort => "sort",
            TrackerKind::DeepSort => "deepsort",
            TrackerKind::ByteTrack => "bytetrack",
            TrackerKind::OcSort => "ocsort",
            TrackerKind::StrongSort => "strongsort",
        }
    }

    /// True when this tracker, with the configuration `config` (TOML; `None`: the defaults),
    /// warps its tracks by the camera motion: StrongSORT unless `ecc = false` (its paper's
    /// ECC), SORT, ByteTrack and OC-SORT with `cmc = true` (BoT-SORT / Deep OC-SORT style, off
    /// by default), never DeepSORT. A configuration that does not parse counts as the defaults
    /// (the tracker's construction reports it).
    pub fn compensates_camera_motion(self, config: Option<&str>) -> bool {
        fn parsed<T: DeserializeOwned + Default>(config: Option<&str>) -> T {
            config
                .and_then(|c| toml::from_str(c).ok())
                .unwrap_or_default()
        }
        match self {
            TrackerKind::StrongSort => parsed::<StrongSortConfig>(config).ecc,
            TrackerKind::Sort => parsed::<SortConfig>(config).cmc,
            TrackerKind::ByteTrack => parsed::<ByteTrackConfig>(config).cmc,
            TrackerKind::OcSort => parsed::<OcSortConfig>(config).cmc,
            TrackerKind::DeepSort => false,
        }
    }

    /// True for the trackers that need appearance embeddings with their detections.
    pub fn uses_embeddings(self) -> bool {
        matches!(self, TrackerKind::DeepSort | TrackerKind::StrongSort)
    }

    /// The default configuration as TOML.
    pub fn default_config_toml(self) -> String {
        fn show<T: Serialize + Default>() -> String {
            toml::to_string(&T::default()).unwrap_or_else(|e| format!("# unavailable: {e}\n"))
        }
        match self {
            TrackerKind::Sort => show::<SortConfig>(),
            TrackerKind::DeepSort => show::<DeepSortConfig>(),
            TrackerKind::ByteTrack => show::<ByteTrackConfig>(),
            TrackerKind::OcSort => show::<OcSortConfig>(),
            TrackerKind::StrongSort => show::<StrongSortConfig>(),
        }
    }
}

impl FromStr for TrackerKind {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        let lower = s.to_ascii_lowercase();
        TrackerKind::ALL
            .into_iter()
            .find(|k| k.name() == lower)
            .ok_or_else(|| {
                Error::Invalid(format!(
                    "unknown tracker {s:?} (expected sort, deepsort, bytetrack, ocsort or strongsort)"
                ))
            })
    }
}

fn parse<T: DeserializeOwned + Default>(kind: TrackerKind, toml_text: Option<&str>) -> Result<T> {
    match toml_text {
        None => Ok(T::default()),
        Some(text) => toml::from_str(text)
            .map_err(|e| Error::Invalid(format!("{} configuration: {e}", kind.name()))),
    }
}

/// Builds a tracker from an optional TOML configuration (the tracker's fields at top level;
/// missing fields keep their defaults, unknown ones are an error) for a video at `frame_rate`,
/// running its numeric kernels on (a clone of the handle to) `backend`.
pub fn build(
    kind: TrackerKind,
    toml_text: Option<&str>,
    frame_rate: f64,
    backend: &SharedBackend,
) -> Result<Box<dyn Tracker>> {
    let backend = backend.clone();
    Ok(match kind {
        TrackerKind::Sort => Box::new(Sort::with_backend(parse(kind, toml_text)?, backend)?),
        TrackerKind::DeepSort => {
            Box::new(DeepSort::with_backend(&parse(kind, toml_text)?, backend)?)
        }
        TrackerKind::ByteTrack => Box::new(ByteTrack::with_backend(
            parse(kind, toml_text)?,
            frame_rate,
            backend,
        )?),
        TrackerKind::OcSort => Box::new(OcSort::with_backend(parse(kind, toml_text)?, backend)?),
        TrackerKind::StrongSort => {
            Box::new(StrongSort::with_backend(&parse(kind, toml_text)?, backend)?)
        }
    })
}

/// Source text of each configuration struct, for the field documentation in the help.
fn config_source(kind: TrackerKind) -> (&'static str, &'static str) {
    match kind {
        TrackerKind::Sort => (include_str!("sort/mod.rs"), "SortConfig"),
        TrackerKind::DeepSort => (include_str!("deepsort/mod.rs"), "DeepSortConfig"),
        TrackerKind::ByteTrack => (include_str!("bytetrack/config.rs"), "ByteTrackConfig"),
        TrackerKind::OcSort => (include_str!("ocsort/mod.rs"), "OcSortConfig"),
        TrackerKind::StrongSort => (include_str!("strongsort/mod.rs"), "StrongSortConfig"),
    }
}

/// The `///` documentation of each `pub` field of struct `name` in `source`.
fn field_docs(source: &str, name: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let Some(start) = source.find(&format!("pub struct {name} {{")) else {
        return out;
    };
    let mut doc = Vec::new();
    for line in source[start..].lines().skip(1) {
        let line = line.trim();
        if line == "}" {
            break;
        }
        if let Some(d) = line.strip_prefix("///") {
            doc.push(d.trim().to_string());
        } else if let Some(field) = line.strip_prefix("pub ") {
            let field = field.split(':').next().unwrap_or("").trim().to_string();
            out.push((field, doc.join(" ")));
            doc.clear();
        } else if !line.starts_with("#[") {
            doc.clear();
        }
    }
    out
}

/// A TOML value as a person would write it (f32 defaults without binary noise).
fn show_value(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => {
            let short = (*f as f32).to_string();
            if short.contains('.') || short.contains('e') || short.contains("inf") {
                short
            } else {
                format!("{short}.0")
            }
        }
        other => other.to_string(),
    }
}

/// Every tracker's parameters with their defaults and meaning, as `crowdsort track --help`
/// shows them.
pub fn parameters_help() -> String {
    let mut s = String::from(
        "Tracker parameters (for --config FILE.toml: the chosen tracker's keys at top level; \
         values shown are the defaults):\n",
    );
    let filter_docs = field_docs(include_str!("filter.rs"), "OutputFilter");
    for kind in TrackerKind::ALL {
        s.push_str(&format!("\n{}:\n", kind.name()));
        let (source, name) = config_source(kind);
        let docs = field_docs(source, name);
        let table: toml::Table = toml::from_str(&kind.default_config_toml()).unwrap_or_default();
        for (field, doc) in &docs {
            let value = match table.get(field) {
                Some(toml::Value::Table(t)) if t.is_empty() => "{}  (a table)".to_string(),
                Some(v) => show_value(v),
                None => "unset".to_string(),
            };
            s.push_str(&format!("  {field} = {value}\n      {doc}\n"));
            if field == "filter" {
                for (sub, sub_doc) in &filter_docs {
                    s.push_str(&format!("      filter.{sub}: {sub_doc}\n"));
                }
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_defaults_parse_back() {
        for kind in TrackerKind::ALL {
            assert_eq!(kind.name().parse::<TrackerKind>().unwrap(), kind);
            let toml = kind.default_config_toml();
            assert!(
                build(kind, Some(&toml), 30.0, &SharedBackend::cpu()).is_ok(),
                "{}: {toml}",
                kind.name()
            );
        }
        assert!("nope".parse::<TrackerKind>().is_err());
    }

    #[test]
    fn unknown_keys_are_rejected() {
        let e = build(
            TrackerKind::Sort,
            Some("max_agee = 3"),
            30.0,
            &SharedBackend::cpu(),
        )
        .err()
        .unwrap();
        assert!(e.to_string().contains("max_agee"), "{e}");
    }

    #[test]
    fn help_lists_every_tracker() {
        let h = parameters_help();
        for kind in TrackerKind::ALL {
            assert!(h.contains(&format!("\n{}:\n", kind.name())));
        }
        assert!(h.contains("track_thresh = 0.6\n"), "{h}");
        for kind in TrackerKind::ALL {
            let (source, name) = config_source(kind);
            let docs = field_docs(source, name);
            let table: toml::Table = toml::from_str(&kind.default_config_toml()).unwrap();
            assert!(!docs.is_empty(), "{}", kind.name());
            for key in table.keys() {
                let doc = docs.iter().find(|(f, _)| f == key);
                assert!(
                    doc.is_some_and(|(_, d)| !d.is_empty()),
                    "{}.{key} has no doc",
                    kind.name()
                );
            }
        }
    }
}
