//! Box geometry shared by every tracker: box-form conversions and overlap measures.
//!
//! Box forms follow the conventions of the reference trackers: `tlwh` and `xyah` from
//! Wojke et al. 2017 (DeepSORT) and Zhang et al. 2022 (ByteTrack), `xysr` from
//! Bewley et al. 2016 (SORT) and Cao et al. 2023 (OC-SORT). All arithmetic is `f32` and
//! free of data-dependent recursion so that a WGSL kernel can mirror it operation by
//! operation.

pub mod boxes;
pub mod grid;
pub mod iou;

pub use boxes::{
    tlwh_to_xyah, tlwh_to_xysr, tlwh_to_xyxy, xyah_to_tlwh, xysr_to_tlwh, xysr_to_xyxy,
    xyxy_to_tlwh, xyxy_to_xysr,
};
pub use grid::{BoxGrid, overlapping_map, overlapping_pairs};
pub use iou::{diou, giou, iou, iou_matrix, iou_plus_one};
