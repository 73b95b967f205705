//! MOTChallenge input and output: `seqinfo.ini`, ground truth, public detections and tracker
//! results (the text layouts of the MOTChallenge benchmark, Dendorfer et al. 2021, as read by
//! TrackEval), with errors that name the file and line of bad input; and image frames
//! ([`images`]: folder listing and JPEG/PNG decoding); and [`sequence`], the value types that
//! trackers take and give ([`SequenceDetections`], [`TrackOutput`]).

pub mod atomic;
pub mod images;
pub mod mot;
pub mod names;
pub mod npy;
mod number;
pub mod seqinfo;
pub mod sequence;
pub mod warps;

pub use atomic::write_atomic;
pub use images::{JpegDecoder, list_images, load_image, load_image_with};
pub use mot::{MotRecord, read_detections, read_gt, read_results, write_results};
pub use seqinfo::{SeqInfo, read_seqinfo};
pub use sequence::{SequenceDetections, TrackOutput};
