//! Offline post-processing of finished tracker results (MOTChallenge rows): the linear gap
//! interpolation of Zhang et al. 2022 (ByteTrack) and the Gaussian-smoothed interpolation (GSI)
//! of Du et al. 2023 (StrongSORT++).

pub mod gsi;
pub mod linear;
