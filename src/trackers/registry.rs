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

/// A TOML value as a person would write it (f32 defaults without binary noise; an empty table
/// named as such).
fn show_value(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => {
            // Rust writes floats without an exponent: "30", "0.6", "inf", "NaN".
            let short = (*f as f32).to_string();
            match f.is_finite() && !short.contains('.') {
                true => format!("{short}.0"),
                false => short,
            }
        }
        toml::Value::Table(t) if t.is_empty() => "{}  (a table)".to_string(),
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
            let value = table.get(field).map_or_else(|| "unset".into(), show_value);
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
    fn which_trackers_warp_and_which_read_embeddings() {
        use TrackerKind::*;
        for (kind, default, switched) in [
            (StrongSort, true, "ecc = false"),
            (Sort, false, "cmc = true"),
            (ByteTrack, false, "cmc = true"),
            (OcSort, false, "cmc = true"),
        ] {
            assert_eq!(kind.compensates_camera_motion(None), default, "{kind:?}");
            assert_eq!(
                kind.compensates_camera_motion(Some(switched)),
                !default,
                "{kind:?}: {switched}"
            );
            // A configuration that does not parse counts as the defaults.
            let broken = format!("{switched}\nno_such_key = 1");
            assert_eq!(kind.compensates_camera_motion(Some(&broken)), default);
        }
        assert!(!DeepSort.compensates_camera_motion(None));
        assert!(!DeepSort.compensates_camera_motion(Some("max_age = 5")));
        let readers: Vec<_> = TrackerKind::ALL
            .into_iter()
            .filter(|k| k.uses_embeddings())
            .collect();
        assert_eq!(readers, [DeepSort, StrongSort]);
    }

    #[test]
    fn values_are_written_as_a_person_would() {
        use toml::Value;
        assert_eq!(show_value(&Value::Float(f64::from(0.6f32))), "0.6");
        assert_eq!(show_value(&Value::Float(30.0)), "30.0");
        assert_eq!(show_value(&Value::Float(f64::INFINITY)), "inf");
        assert_eq!(show_value(&Value::Integer(30)), "30");
        assert_eq!(show_value(&Value::Boolean(false)), "false");
        assert_eq!(
            show_value(&Value::Table(toml::Table::new())),
            "{}  (a table)"
        );
        let full: toml::Table = toml::from_str("min_box_area = 100.0").unwrap();
        assert_eq!(
            show_value(&Value::Table(full.clone())),
            Value::Table(full).to_string()
        );
    }

    #[test]
    fn field_docs_keep_attributes_and_drop_stray_lines() {
        let source = "pub struct Other {\n    /// not this\n    pub a: u8,\n}\n\
                      pub struct Cfg {\n    /// Kept across\n    /// two lines.\n    \
                      #[serde(default)]\n    pub first: f32,\n    /// Dropped by the comment.\n    \
                      // a comment\n    pub second: Option<u32>,\n}\n";
        let docs = field_docs(source, "Cfg");
        let want = [("first", "Kept across two lines."), ("second", "")];
        let want: Vec<_> = want.map(|(f, d)| (f.to_string(), d.to_string())).into();
        assert_eq!(docs, want);
        assert!(field_docs(source, "Missing").is_empty());
    }

    #[test]
    fn help_lists_the_filter_keys_under_each_filter() {
        let h = parameters_help();
        let filtered = TrackerKind::ALL
            .into_iter()
            .filter(|k| k.default_config_toml().contains("[filter]"))
            .count();
        assert_eq!(filtered, 1, "ByteTrack's output filter");
        assert_eq!(
            h.matches("  filter = {}  (a table)\n").count(),
            filtered,
            "{h}"
        );
        let keys = h.matches("\n      filter.min_box_area: ").count();
        assert_eq!(keys, filtered, "{h}");
        for block in h.split("  filter = {}  (a table)\n").skip(1) {
            let next: Vec<_> = block.lines().skip(1).take(2).collect();
            assert!(
                next[0].starts_with("      filter.min_box_area: Drop"),
                "{next:?}"
            );
            assert!(
                next[1].starts_with("      filter.max_aspect: Drop"),
                "{next:?}"
            );
        }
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
