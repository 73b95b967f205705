//! Checks of the frame input every tracker validates ([`Detections::validate`]) and of the
//! appearance filter ([`EmbedFilter`]), at their boundaries.

use super::*;

fn dets<'a>(tlwh: &'a [[f32; 4]], scores: &'a [f32], emb: Option<&'a [f32]>) -> Detections<'a> {
    Detections {
        tlwh,
        scores,
        embeddings: emb,
        embedding_dim: 2,
    }
}

#[test]
fn validate_accepts_positive_boxes_and_any_finite_score() {
    let boxes = [[0.0, 0.0, 1e-3, 1e-3], [-5.0, -5.0, 10.0, 20.0]];
    assert!(dets(&boxes, &[-3.5, 0.0], None).validate(1).is_ok());
    let emb = [1.0, 0.0, 0.0, 1.0];
    assert!(dets(&boxes, &[0.5, 0.5], Some(&emb)).validate(1).is_ok());
    assert!(dets(&[], &[], None).validate(1).is_ok());
}

#[test]
fn validate_names_the_frame_and_the_detection() {
    let good = [1.0, 2.0, 3.0, 4.0];
    let bad_boxes = [
        [1.0, 2.0, 0.0, 4.0],
        [1.0, 2.0, 3.0, 0.0],
        [1.0, 2.0, -3.0, 4.0],
        [1.0, 2.0, 3.0, -4.0],
        [f32::NAN, 2.0, 3.0, 4.0],
        [1.0, f32::INFINITY, 3.0, 4.0],
    ];
    for b in bad_boxes {
        let boxes = [good, b];
        let e = dets(&boxes, &[0.9, 0.9], None).validate(7).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("frame 7") && msg.contains("detection 1"),
            "{b:?}: {msg}"
        );
    }
    for s in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let boxes = [good];
        let e = dets(&boxes, &[s], None).validate(3).unwrap_err();
        assert!(e.to_string().contains("detection 0"), "{s}: {e}");
    }
}

#[test]
fn validate_checks_the_counts() {
    let boxes = [[0.0, 0.0, 1.0, 1.0]; 2];
    let e = dets(&boxes, &[0.9], None).validate(2).unwrap_err();
    assert!(e.to_string().contains("2 boxes but 1 scores"), "{e}");
    let e = dets(&boxes, &[0.9, 0.9], Some(&[1.0, 0.0, 1.0]))
        .validate(2)
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("3 embedding values for 2 detections of dimension 2"),
        "{e}"
    );
}

#[test]
fn embeddings_are_the_rows_of_their_detections() {
    let boxes = [[0.0, 0.0, 1.0, 1.0]; 3];
    let emb = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
    let d = dets(&boxes, &[0.9; 3], Some(&emb));
    assert_eq!(d.len(), 3);
    assert!(!d.is_empty());
    assert_eq!(d.embedding(0), Some(&emb[0..2]));
    assert_eq!(d.embedding(2), Some(&emb[4..6]));
    assert_eq!(dets(&boxes, &[0.9; 3], None).embedding(1), None);
    assert!(dets(&[], &[], None).is_empty());
}

#[test]
fn the_embed_filter_keeps_its_bounds() {
    let f = EmbedFilter {
        min_score: 0.3,
        min_height: 20.0,
    };
    assert!(f.wants([0.0, 0.0, 5.0, 20.0], 0.3));
    assert!(!f.wants([0.0, 0.0, 5.0, 19.99], 0.3));
    assert!(!f.wants([0.0, 0.0, 5.0, 20.0], 0.2999));
    // The width plays no part.
    assert!(f.wants([0.0, 0.0, 0.0, 50.0], 1.0));
}
