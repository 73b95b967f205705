//! Offline post-processing of finished tracker results (MOTChallenge rows), e.g. the linear
//! gap interpolation of Zhang et al. 2022 (ByteTrack).

pub mod linear;
