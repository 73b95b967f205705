//! Camera motion: the pose of each frame as a similarity transform from scene (world)
//! coordinates to image pixels, and the per-frame warp `pose_k * pose_{k-1}^-1` in StrongSORT's
//! `ecc.json` convention (it maps points of frame `k - 1` into frame `k`). Frame 1 has the
//! identity pose, so scene coordinates are the first frame's pixels.

use super::config::CameraMotion;
use super::rng::{Rng, stream};

/// A 2D affine map `p -> A p + b`, stored as the top two rows of a 3x3 matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Affine(pub [[f64; 3]; 2]);

impl Affine {
    pub const IDENTITY: Affine = Affine([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);

    /// Zoom `s` and rotation `theta` about the point `c`, then a shift by `t`.
    pub fn similarity(s: f64, theta: f64, c: [f64; 2], t: [f64; 2]) -> Affine {
        let (sin, cos) = theta.sin_cos();
        let (a, b, cc, d) = (s * cos, -s * sin, s * sin, s * cos);
        Affine([
            [a, b, c[0] + t[0] - (a * c[0] + b * c[1])],
            [cc, d, c[1] + t[1] - (cc * c[0] + d * c[1])],
        ])
    }

    pub fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        let m = &self.0;
        (
            m[0][0] * x + m[0][1] * y + m[0][2],
            m[1][0] * x + m[1][1] * y + m[1][2],
        )
    }

    /// The isotropic scale (square root of the determinant).
    pub fn scale(&self) -> f64 {
        let m = &self.0;
        (m[0][0] * m[1][1] - m[0][1] * m[1][0]).abs().sqrt()
    }

    pub fn inverse(&self) -> Affine {
        let m = &self.0;
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        let (a, b, c, d) = (m[1][1] / det, -m[0][1] / det, -m[1][0] / det, m[0][0] / det);
        Affine([
            [a, b, -(a * m[0][2] + b * m[1][2])],
            [c, d, -(c * m[0][2] + d * m[1][2])],
        ])
    }

    /// `self` after `first`: `p -> self(first(p))`.
    pub fn after(&self, first: &Affine) -> Affine {
        let (m, n) = (&self.0, &first.0);
        let mut out = [[0.0; 3]; 2];
        for r in 0..2 {
            for c in 0..3 {
                out[r][c] =
                    m[r][0] * n[0][c] + m[r][1] * n[1][c] + if c == 2 { m[r][2] } else { 0.0 };
            }
        }
        Affine(out)
    }

    /// As a 3x3 `f32` matrix with the last row `[0, 0, 1]`.
    pub fn to_warp(self) -> glam::Mat3 {
        let m = self.0;
        crate::io::warps::warp_from_rows([
            [m[0][0] as f32, m[0][1] as f32, m[0][2] as f32],
            [m[1][0] as f32, m[1][1] as f32, m[1][2] as f32],
            [0.0, 0.0, 1.0],
        ])
    }

    /// From a 3x3 warp (the last row is ignored).
    pub fn from_warp(w: &glam::Mat3) -> Affine {
        let r = |i: usize| w.row(i).as_dvec3().to_array();
        Affine([r(0), r(1)])
    }
}

/// Pan amplitudes as fractions of the image size, and periods in seconds.
const PAN_X: (f64, f64) = (0.10, 16.0);
const PAN_Y: (f64, f64) = (0.04, 23.0);
const PAN_ZOOM: (f64, f64) = (0.04, 29.0);
/// Shake: translation std in pixels per 1080 image rows, rotation (rad) and zoom std, and the
/// correlation time of the motion in seconds.
const SHAKE_PX_PER_1080: f64 = 4.0;
const SHAKE_ROT: f64 = 0.0015;
const SHAKE_ZOOM: f64 = 0.0015;
const SHAKE_TAU: f64 = 0.25;

/// The camera's pose over time.
#[derive(Debug, Clone)]
pub(crate) struct Camera {
    motion: CameraMotion,
    fps: f64,
    size: [f64; 2],
    rng: Rng,
    /// Shake state: translation x, y, rotation, zoom offset.
    shake: [f64; 4],
    frame: u32,
}

impl Camera {
    pub fn new(motion: CameraMotion, seed: u64, fps: f64, width: u32, height: u32) -> Self {
        Self {
            motion,
            fps,
            size: [width as f64, height as f64],
            rng: Rng::new(seed, stream::CAMERA, 0),
            shake: [0.0; 4],
            frame: 0,
        }
    }

    fn shake_px(&self) -> f64 {
        SHAKE_PX_PER_1080 * self.size[0].min(self.size[1]) / 1080.0
    }

    /// How far beyond the first frame's view (x, y) the camera can see, in scene pixels.
    pub fn reach(&self) -> [f64; 2] {
        let [w, h] = self.size;
        match self.motion {
            CameraMotion::None => [0.0, 0.0],
            CameraMotion::Shake => {
                let r = 5.0 * self.shake_px() + 5.0 * (SHAKE_ROT + SHAKE_ZOOM) * w.max(h);
                [r, r]
            }
            CameraMotion::Pan => {
                let z = PAN_ZOOM.0 / (1.0 - PAN_ZOOM.0);
                [
                    PAN_X.0 * w + z * w / 2.0 + 2.0,
                    PAN_Y.0 * h + z * h / 2.0 + 2.0,
                ]
            }
        }
    }

    /// The pose of the next frame (the first call gives frame 1, the identity).
    pub fn next_pose(&mut self) -> Affine {
        self.frame += 1;
        let t = f64::from(self.frame - 1) / self.fps;
        let centre = [self.size[0] / 2.0, self.size[1] / 2.0];
        match self.motion {
            CameraMotion::None => Affine::IDENTITY,
            CameraMotion::Shake => {
                if self.frame > 1 {
                    let a = (-1.0 / (self.fps * SHAKE_TAU)).exp();
                    let k = (1.0 - a * a).sqrt();
                    let stds = [self.shake_px(), self.shake_px(), SHAKE_ROT, SHAKE_ZOOM];
                    for (s, std) in self.shake.iter_mut().zip(stds) {
                        *s = a * *s + k * std * self.rng.normal();
                    }
                }
                let [x, y, rot, zoom] = self.shake;
                Affine::similarity(1.0 + zoom, rot, centre, [x, y])
            }
            CameraMotion::Pan => {
                let wave =
                    |(amp, period): (f64, f64)| amp * (std::f64::consts::TAU * t / period).sin();
                // The camera moves right and down, so the scene moves left and up.
                let (x, y) = (-wave(PAN_X) * self.size[0], -wave(PAN_Y) * self.size[1]);
                Affine::similarity(1.0 + wave(PAN_ZOOM), 0.0, centre, [x, y])
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warps_chain_poses() {
        for motion in [CameraMotion::Shake, CameraMotion::Pan] {
            let mut cam = Camera::new(motion, 3, 30.0, 1920, 1080);
            let first = cam.next_pose();
            assert_eq!(first, Affine::IDENTITY);
            let mut prev = first;
            for _ in 0..50 {
                let pose = cam.next_pose();
                let warp = pose.after(&prev.inverse());
                let (x, y) = (321.0, 654.0);
                let (px, py) = prev.apply(x, y);
                let (wx, wy) = warp.apply(px, py);
                let (qx, qy) = pose.apply(x, y);
                assert!((wx - qx).abs() < 1e-9 && (wy - qy).abs() < 1e-9);
                prev = pose;
            }
            assert_ne!(prev, Affine::IDENTITY, "{motion} must move");
        }
        let mut still = Camera::new(CameraMotion::None, 3, 30.0, 640, 480);
        assert!((0..5).all(|_| still.next_pose() == Affine::IDENTITY));
    }
}
