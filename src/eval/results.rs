//! Evaluation results of one sequence or of several combined, and their TrackEval field
//! listings: the summary (`pedestrian_summary.txt` order, percentages) and the detailed rows
//! (`pedestrian_detailed.csv` columns, fractions), following TrackEval's `_base_metric.py`.

use super::clear::Clear;
use super::hota::{Alphas, Hota, alphas, pairwise_sum};
use super::identity::Identity;

/// A field value: counts are integers, everything else a float.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A count.
    Int(i64),
    /// A ratio or other real value.
    Float(f64),
}

impl Value {
    /// The value as f64.
    pub fn as_f64(self) -> f64 {
        match self {
            Value::Int(i) => i as f64,
            Value::Float(f) => f,
        }
    }
}

impl serde::Serialize for Value {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            Value::Int(i) => s.serialize_i64(i),
            Value::Float(f) => s.serialize_f64(f),
        }
    }
}

/// TrackEval's Count metric: boxes and distinct ids of each side.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Count {
    /// `Dets`: tracker boxes.
    pub dets: u64,
    /// `GT_Dets`: ground-truth boxes.
    pub gt_dets: u64,
    /// `IDs`: tracker ids.
    pub ids: u64,
    /// `GT_IDs`: ground-truth ids.
    pub gt_ids: u64,
}

/// All metrics of one sequence, or of several combined with [`Metrics::combine`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// HOTA family, per alpha.
    pub hota: Hota,
    /// CLEAR MOT.
    pub clear: Clear,
    /// IDF1 and friends.
    pub identity: Identity,
    /// Box and id counts.
    pub count: Count,
}

/// Field names of the summary, in TrackEval's order.
pub const SUMMARY_FIELDS: [&str; 39] = [
    "HOTA",
    "DetA",
    "AssA",
    "DetRe",
    "DetPr",
    "AssRe",
    "AssPr",
    "LocA",
    "OWTA",
    "HOTA(0)",
    "LocA(0)",
    "HOTALocA(0)",
    "MOTA",
    "MOTP",
    "MODA",
    "CLR_Re",
    "CLR_Pr",
    "MTR",
    "PTR",
    "MLR",
    "CLR_TP",
    "CLR_FN",
    "CLR_FP",
    "IDSW",
    "MT",
    "PT",
    "ML",
    "Frag",
    "sMOTA",
    "IDF1",
    "IDR",
    "IDP",
    "IDTP",
    "IDFN",
    "IDFP",
    "Dets",
    "GT_Dets",
    "IDs",
    "GT_IDs",
];

/// `np.mean` of a per-alpha array (numpy's pairwise sum, then the division).
fn mean(a: &Alphas) -> f64 {
    pairwise_sum(a) / a.len() as f64
}

fn int(v: u64) -> Value {
    Value::Int(v as i64)
}

impl Metrics {
    /// Combines per-sequence results as TrackEval's `combine_sequences` does for each metric.
    pub fn combine(parts: &[Metrics]) -> Metrics {
        let hota: Vec<Hota> = parts.iter().map(|m| m.hota).collect();
        let clear: Vec<Clear> = parts.iter().map(|m| m.clear).collect();
        let identity: Vec<Identity> = parts.iter().map(|m| m.identity).collect();
        let sum = |f: fn(&Count) -> u64| parts.iter().map(|m| f(&m.count)).sum();
        Metrics {
            hota: Hota::combine(&hota),
            clear: Clear::combine(&clear),
            identity: Identity::combine(&identity),
            count: Count {
                dets: sum(|c| c.dets),
                gt_dets: sum(|c| c.gt_dets),
                ids: sum(|c| c.ids),
                gt_ids: sum(|c| c.gt_ids),
            },
        }
    }

    /// The HOTA per-alpha arrays by TrackEval name, in TrackEval's order.
    fn hota_arrays(&self) -> [(&'static str, &Alphas); 12] {
        let h = &self.hota;
        [
            ("HOTA", &h.hota),
            ("DetA", &h.det_a),
            ("AssA", &h.ass_a),
            ("DetRe", &h.det_re),
            ("DetPr", &h.det_pr),
            ("AssRe", &h.ass_re),
            ("AssPr", &h.ass_pr),
            ("LocA", &h.loc_a),
            ("OWTA", &h.owta),
            ("HOTA_TP", &h.tp),
            ("HOTA_FN", &h.fn_),
            ("HOTA_FP", &h.fp),
        ]
    }

    fn clear_ratios(&self) -> [(&'static str, f64); 9] {
        let c = &self.clear;
        [
            ("MOTA", c.mota),
            ("MOTP", c.motp),
            ("MODA", c.moda),
            ("CLR_Re", c.recall),
            ("CLR_Pr", c.precision),
            ("MTR", c.mt_ratio),
            ("PTR", c.pt_ratio),
            ("MLR", c.ml_ratio),
            ("sMOTA", c.smota),
        ]
    }

    fn clear_counts(&self) -> [(&'static str, u64); 9] {
        let c = &self.clear.counts;
        [
            ("CLR_TP", c.true_pos),
            ("CLR_FN", c.false_neg),
            ("CLR_FP", c.false_pos),
            ("IDSW", c.id_switches),
            ("MT", c.mostly_tracked),
            ("PT", c.partially_tracked),
            ("ML", c.mostly_lost),
            ("Frag", c.fragmentations),
            ("CLR_Frames", c.frames),
        ]
    }

    fn identity_and_count(&self) -> [(&'static str, Value); 10] {
        let (i, n) = (&self.identity, &self.count);
        [
            ("IDF1", Value::Float(i.idf1)),
            ("IDR", Value::Float(i.idr)),
            ("IDP", Value::Float(i.idp)),
            ("IDTP", int(i.idtp)),
            ("IDFN", int(i.idfn)),
            ("IDFP", int(i.idfp)),
            ("Dets", int(n.dets)),
            ("GT_Dets", int(n.gt_dets)),
            ("IDs", int(n.ids)),
            ("GT_IDs", int(n.gt_ids)),
        ]
    }

    /// The summary fields as TrackEval prints them ([`SUMMARY_FIELDS`] order): ratios in
    /// percent (HOTA arrays averaged over the alphas), counts as integers.
    pub fn summary(&self) -> Vec<(&'static str, Value)> {
        let pct = |v: f64| Value::Float(100.0 * v);
        let mut out: Vec<(&'static str, Value)> = self.hota_arrays()[..9]
            .iter()
            .map(|&(k, a)| (k, pct(mean(a))))
            .collect();
        out.push(("HOTA(0)", pct(self.hota.hota0())));
        out.push(("LocA(0)", pct(self.hota.loc_a0())));
        out.push(("HOTALocA(0)", pct(self.hota.hota_loc_a0())));
        let ratios = self.clear_ratios();
        out.extend(ratios[..8].iter().map(|&(k, v)| (k, pct(v))));
        out.extend(self.clear_counts()[..8].iter().map(|&(k, v)| (k, int(v))));
        out.push(("sMOTA", pct(ratios[8].1)));
        for (k, v) in self.identity_and_count() {
            out.push((k, if let Value::Float(f) = v { pct(f) } else { v }));
        }
        out
    }

    /// One summary field by its TrackEval name (`"HOTA"`, `"IDSW"`, ...), as [`Self::summary`]
    /// gives it (ratios in percent); `None` for a name it does not list.
    pub fn field(&self, name: &str) -> Option<f64> {
        self.summary()
            .into_iter()
            .find(|(k, _)| *k == name)
            .map(|(_, v)| v.as_f64())
    }

    /// The columns of TrackEval's detailed CSV (ratios as fractions), in its order: HOTA's
    /// scalars and per-alpha arrays (`HOTA___5` .. `HOTA___95`, `HOTA___AUC` = mean), CLEAR's
    /// floats then counts, Identity, Count.
    pub fn detailed(&self) -> Vec<(String, Value)> {
        let mut out = vec![
            ("HOTA(0)".to_string(), Value::Float(self.hota.hota0())),
            ("LocA(0)".to_string(), Value::Float(self.hota.loc_a0())),
            (
                "HOTALocA(0)".to_string(),
                Value::Float(self.hota.hota_loc_a0()),
            ),
        ];
        let labels = alphas().map(|a| (100.0 * a) as u32);
        for (name, arr) in self.hota_arrays() {
            out.extend(
                labels
                    .iter()
                    .zip(arr)
                    .map(|(l, &v)| (format!("{name}___{l}"), Value::Float(v))),
            );
            out.push((format!("{name}___AUC"), Value::Float(mean(arr))));
        }
        let c = &self.clear;
        out.extend(
            self.clear_ratios()
                .iter()
                .map(|&(k, v)| (k.to_string(), Value::Float(v))),
        );
        for (k, v) in [
            ("CLR_F1", c.f1),
            ("FP_per_frame", c.fp_per_frame),
            ("MOTAL", c.motal),
            ("MOTP_sum", c.counts.motp_sum),
        ] {
            out.push((k.to_string(), Value::Float(v)));
        }
        out.extend(
            self.clear_counts()
                .iter()
                .map(|&(k, v)| (k.to_string(), int(v))),
        );
        out.extend(
            self.identity_and_count()
                .iter()
                .map(|&(k, v)| (k.to_string(), v)),
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::super::{NUM_ALPHAS, SeqData, evaluate};
    use super::*;

    /// Three frames of two gt and two tracker ids, one tracker box missing in the last.
    fn metrics() -> Metrics {
        let frames = [
            (vec![0, 1], vec![0, 1], vec![0.9, 0.0, 0.0, 0.6]),
            (vec![0, 1], vec![0, 1], vec![0.8, 0.0, 0.1, 0.4]),
            (vec![0, 1], vec![0], vec![0.7, 0.2]),
        ];
        evaluate(&SeqData::from_frames("x", frames).unwrap()).unwrap()
    }

    #[test]
    fn summary_lists_trackeval_fields_in_percent() {
        let m = metrics();
        let summary = m.summary();
        let names: Vec<&str> = summary.iter().map(|(k, _)| *k).collect();
        assert_eq!(names, SUMMARY_FIELDS);
        let get = |name: &str| summary.iter().find(|(k, _)| *k == name).unwrap().1;
        let close = |v: Value, want: f64| (v.as_f64() - want).abs() < 1e-12;
        let hota_mean = m.hota.hota.iter().sum::<f64>() / NUM_ALPHAS as f64;
        assert!(hota_mean > 0.1 && m.clear.mota > 0.1 && m.clear.smota != m.clear.mota);
        assert!(close(get("HOTA"), 100.0 * hota_mean));
        assert!(close(get("HOTA(0)"), 100.0 * m.hota.hota[0]));
        assert!(close(
            get("HOTALocA(0)"),
            100.0 * m.hota.hota[0] * m.hota.loc_a[0]
        ));
        assert!(close(get("MOTA"), 100.0 * m.clear.mota));
        assert!(close(get("MLR"), 100.0 * m.clear.ml_ratio));
        assert!(close(get("sMOTA"), 100.0 * m.clear.smota));
        assert!(close(get("IDF1"), 100.0 * m.identity.idf1));
        assert_eq!(get("CLR_TP"), Value::Int(m.clear.counts.true_pos as i64));
        assert_eq!(
            get("Frag"),
            Value::Int(m.clear.counts.fragmentations as i64)
        );
        assert_eq!(get("GT_Dets"), Value::Int(6));
        assert_eq!(m.field("Dets"), Some(5.0));
        assert_eq!(m.field("MOTA"), Some(get("MOTA").as_f64()));
        assert_eq!(m.field("CLR_Frames"), None);
    }

    #[test]
    fn detailed_lists_trackeval_columns_as_fractions() {
        let m = metrics();
        let rows = m.detailed();
        // 3 scalars, 12 arrays of 19 alphas and their mean, 9 + 4 CLEAR floats, 9 counts,
        // Identity and Count.
        assert_eq!(rows.len(), 3 + 12 * 20 + 13 + 9 + 10);
        let get = |name: &str| rows.iter().find(|(k, _)| k == name).unwrap().1;
        assert_eq!(rows[3].0, "HOTA___5");
        assert_eq!(rows[22].0, "HOTA___AUC");
        assert_eq!(get("HOTA___5"), Value::Float(m.hota.hota[0]));
        assert_eq!(get("HOTA___95"), Value::Float(m.hota.hota[18]));
        let mean = m.hota.det_a.iter().sum::<f64>() / NUM_ALPHAS as f64;
        assert!((get("DetA___AUC").as_f64() - mean).abs() < 1e-12);
        assert_eq!(get("HOTA_FP___50"), Value::Float(m.hota.fp[9]));
        assert_eq!(get("HOTALocA(0)"), Value::Float(m.hota.hota_loc_a0()));
        assert_eq!(get("MOTA"), Value::Float(m.clear.mota));
        assert_eq!(get("sMOTA"), Value::Float(m.clear.smota));
        assert_eq!(get("MOTP_sum"), Value::Float(m.clear.counts.motp_sum));
        assert_eq!(get("CLR_Frames"), Value::Int(3));
        assert_eq!(get("IDTP"), Value::Int(m.identity.idtp as i64));
        assert_eq!(Value::Float(2.5).as_f64(), 2.5);
        assert_eq!(Value::Int(-3).as_f64(), -3.0);
    }
}
