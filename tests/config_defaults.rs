//! Every configuration's `Default` pinned value by value, next to where the value comes from.
//!
//! The parity tests see a changed default only when it moves a MOT17 or MOT15 figure by more
//! than its printed precision; some defaults (a threshold nudged by 0.01, a buffer by one frame)
//! can stay inside it. These pins fail on any change. Each pinned TOML lists every key the
//! default serialises (asserted below), so a key left out cannot fall back to the default and
//! pass unseen. Sources: the official repositories' argument defaults, read through their code
//! (abewley/sort `sort.py`, nwojke/deep_sort `deep_sort_app.py` + `tracker.py`,
//! ifzhang/ByteTrack `tools/track.py` + `byte_tracker.py`, noahcao/OC_SORT `ocsort.py`,
//! dyhBUPT/StrongSORT `opts.py`), and the papers.

use std::collections::BTreeSet;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crowdsort::appearance::reid::ReidConfig;
use crowdsort::detect::DetectConfig;
use crowdsort::motion::cmc::CmcConfig;
use crowdsort::trackers::TrackerKind;
use crowdsort::trackers::bytetrack::ByteTrackConfig;
use crowdsort::trackers::deepsort::DeepSortConfig;
use crowdsort::trackers::ocsort::OcSortConfig;
use crowdsort::trackers::postprocess::gsi::GsiConfig;
use crowdsort::trackers::postprocess::linear::LinearInterpolation;
use crowdsort::trackers::sort::SortConfig;
use crowdsort::trackers::strongsort::StrongSortConfig;

/// Parses `pinned`, checks it names exactly the keys `T::default()` serialises, and that it
/// equals `T::default()` field for field.
fn check<T>(name: &str, pinned: &str)
where
    T: Default + Serialize + DeserializeOwned + PartialEq + std::fmt::Debug,
{
    let parsed: T = toml::from_str(pinned).unwrap_or_else(|e| panic!("{name}: {e}"));
    let keys = |s: &str| -> BTreeSet<String> {
        let t: toml::Table = toml::from_str(s).unwrap();
        t.keys().cloned().collect()
    };
    let default_toml = toml::to_string(&T::default()).unwrap();
    assert_eq!(keys(pinned), keys(&default_toml), "{name}: pinned keys");
    assert_eq!(parsed, T::default(), "{name}: a default changed");
}

#[test]
fn sort_defaults() {
    check::<SortConfig>(
        "sort",
        r#"
        max_age = 1          # sort.py --max_age 1
        min_hits = 3         # sort.py --min_hits 3
        iou_threshold = 0.3  # sort.py --iou_threshold 0.3
        cmc = false          # no camera-motion compensation in the official code
        "#,
    );
}

#[test]
fn deepsort_defaults() {
    check::<DeepSortConfig>(
        "deepsort",
        r#"
        min_confidence = 0.8        # deep_sort_app.py --min_confidence 0.8
        min_detection_height = 0.0  # --min_detection_height 0
        nms_max_overlap = 1.0       # --nms_max_overlap 1.0
        max_cosine_distance = 0.2   # --max_cosine_distance 0.2
        nn_budget = 100             # the official README's command line
        max_iou_distance = 0.7      # tracker.py Tracker(max_iou_distance=0.7)
        max_age = 30                # Tracker(max_age=30)
        n_init = 3                  # Tracker(n_init=3)
        "#,
    );
}

#[test]
fn bytetrack_defaults() {
    check::<ByteTrackConfig>(
        "bytetrack",
        r#"
        track_thresh = 0.6               # MOT17 evaluation's --track_thresh
        low_thresh = 0.1                 # byte_tracker.py: scores > 0.1 for the second round
        new_track_margin = 0.1           # det_thresh = track_thresh + 0.1
        match_thresh = 0.9               # MOT17 --match_thresh
        second_match_thresh = 0.5        # second association, thresh=0.5
        unconfirmed_match_thresh = 0.7   # unconfirmed tracks, thresh=0.7
        track_buffer = 30                # --track_buffer 30
        duplicate_thresh = 0.15          # remove_duplicate_stracks: pdist < 0.15
        mot20 = false                    # --mot20 off
        iou_plus_one = true              # cython_bbox's +1 pixel extents
        std_weight_position = 0.05       # kalman_filter.py 1/20
        std_weight_velocity = 0.00625    # kalman_filter.py 1/160
        cmc = false                      # no camera-motion compensation in the official code
        [filter]                         # no output filter
        "#,
    );
    // `frame_rate = None` is not serialised (TOML has no null); pin it separately.
    assert_eq!(ByteTrackConfig::default().frame_rate, None);
}

#[test]
fn ocsort_defaults() {
    check::<OcSortConfig>(
        "ocsort",
        r#"
        det_thresh = 0.6      # MOT17 evaluation's --track_thresh 0.6
        low_thresh = 0.1      # ocsort.py: inds_low = scores > 0.1
        max_age = 30          # OCSort(max_age=30)
        min_hits = 3          # OCSort(min_hits=3)
        iou_threshold = 0.3   # OCSort(iou_threshold=0.3)
        delta_t = 3           # OCSort(delta_t=3)
        inertia = 0.2         # OCSort(inertia=0.2)
        asso_func = "iou"     # OCSort(asso_func="iou")
        use_byte = false      # OCSort(use_byte=False)
        cmc = false           # no camera-motion compensation in the official code
        "#,
    );
}

#[test]
fn strongsort_defaults() {
    check::<StrongSortConfig>(
        "strongsort",
        r#"
        min_confidence = 0.6        # opts.py min_confidence 0.6
        min_detection_height = 0.0  # min_detection_height 0
        nms_max_overlap = 1.0       # nms_max_overlap 1.0
        max_cosine_distance = 0.45  # 0.4 with --BoT, + 0.05 with --MC
        ema = true                  # --EMA
        ema_alpha = 0.9             # EMA_alpha 0.9
        nn_budget = 100             # nn_budget 100 without --EMA (1 with it, unused then)
        nsa = true                  # --NSA
        mc = true                   # --MC
        mc_lambda = 0.98            # MC_lambda 0.98
        cascade = false             # --woC
        ecc = true                  # --ECC
        max_warp_distance = 100.0   # camera_update ignores warps this far from identity
        max_iou_distance = 0.7      # Tracker(max_iou_distance=0.7)
        max_age = 30                # max_age 30
        n_init = 3                  # n_init 3
        "#,
    );
}

#[test]
fn postprocessing_defaults() {
    check::<GsiConfig>(
        "gsi",
        r#"
        interval = 20  # StrongSORT++ GSI: interval 20
        tau = 10.0     # tau 10
        "#,
    );
    check::<LinearInterpolation>(
        "linear",
        r#"
        min_track_len = 5  # ByteTrack interpolation.py n_min = 5
        max_gap = 19       # n_dti = 20 with its strict `b - a < n_dti`
        "#,
    );
}

#[test]
fn detector_reid_and_camera_motion_defaults() {
    check::<DetectConfig>(
        "detect",
        r#"
        input_size = 640               # Ultralytics imgsz 640
        conf = 0.25                    # Ultralytics predict conf 0.25
        iou = 0.7                      # Ultralytics predict iou 0.7
        max_det = 300                  # Ultralytics max_det 300
        intra_threads = 0              # ONNX Runtime chooses
        graph_optimization = "all"     # ONNX Runtime's default level
        "#,
    );
    assert_eq!(
        DetectConfig::default().classes,
        None,
        "every class by default"
    );
    check::<ReidConfig>(
        "reid",
        r#"
        max_batch = 32
        intra_threads = 0
        mean = [0.485, 0.456, 0.406]   # torchreid / ImageNet
        std = [0.229, 0.224, 0.225]
        "#,
    );
    check::<CmcConfig>(
        "cmc",
        r#"
        scale = 0.1            # StrongSORT ECC: resize by 0.1
        motion = "euclidean"   # MOTION_EUCLIDEAN
        max_iterations = 100   # 100 iterations
        eps = 1e-5             # termination eps 1e-5
        resize = "linear"      # cv2.resize INTER_LINEAR
        phase_refine = true    # crowdsort's phase method: ECC refinement on
        "#,
    );
}

/// The registry's TOML (what `track --help` prints and `--config` starts from) is the same
/// `Default` the pins above hold.
#[test]
fn registry_serves_the_pinned_defaults() {
    fn same<T: Default + DeserializeOwned + PartialEq + std::fmt::Debug>(kind: TrackerKind) {
        let parsed: T = toml::from_str(&kind.default_config_toml()).unwrap();
        assert_eq!(parsed, T::default(), "{}", kind.name());
    }
    same::<SortConfig>(TrackerKind::Sort);
    same::<DeepSortConfig>(TrackerKind::DeepSort);
    same::<ByteTrackConfig>(TrackerKind::ByteTrack);
    same::<OcSortConfig>(TrackerKind::OcSort);
    same::<StrongSortConfig>(TrackerKind::StrongSort);
}
