//! Placing people: drawing a group's kind and members, its start in the world, and the border
//! point where a replacement group enters.

use super::{Behaviour, Crowd, Group, Kind, Person};
use crate::synth::rng::Rng;

impl Crowd {
    pub(super) fn draw_kind(&mut self) -> Kind {
        let c = &self.cfg;
        let u = self.rng.uniform() as f32;
        if u < c.static_fraction {
            Kind::Static
        } else if u < c.static_fraction + c.flow_fraction {
            Kind::Flow
        } else if u < c.static_fraction + c.flow_fraction + c.hotspot_fraction
            && !self.spots.is_empty()
        {
            Kind::Hotspot
        } else {
            Kind::Wander
        }
    }

    /// Member `k` of a group of `group_size`.
    pub(super) fn new_person(&mut self, k: usize, group_size: usize) -> Person {
        let c = &self.cfg;
        let height = self.rng.range(c.min_height as f64, c.max_height as f64) as f32;
        let aspect = c.aspect * self.rng.range(0.85, 1.15) as f32;
        let mean_h = (c.min_height + c.max_height) / 2.0;
        // Side by side, about a shoulder width apart, a little spread in depth.
        let offset = if group_size > 1 {
            let slot = k as f32 - (group_size - 1) as f32 / 2.0;
            [
                (slot * 0.45 + self.rng.range(-0.05, 0.05) as f32) * mean_h,
                self.rng.range(-0.08, 0.08) as f32 * mean_h,
            ]
        } else {
            [0.0, 0.0]
        };
        let id = self.next_id;
        self.next_id += 1;
        Person {
            id,
            height,
            aspect,
            offset,
            phase: self.rng.range(0.0, std::f64::consts::TAU) as f32,
        }
    }

    /// Perspective scale at scene row `y`.
    pub(super) fn scale(&self, y: f64) -> f64 {
        (1.0 + self.cfg.perspective as f64 * (2.0 * y / self.view_h - 1.0)).max(0.05)
    }

    pub(super) fn random_heading(&mut self) -> f64 {
        self.rng.range(0.0, std::f64::consts::TAU)
    }

    pub(super) fn flow_dir(&mut self) -> [f64; 2] {
        let axis = self.rng.below(self.cfg.flows.max(1) as usize);
        let angle = axis as f64 * std::f64::consts::PI / self.cfg.flows.max(1) as f64;
        let sign = if self.rng.chance(0.5) { 1.0 } else { -1.0 };
        [sign * angle.cos(), sign * angle.sin()]
    }

    /// A point on the world border from which walking along `dir` crosses the world.
    pub(super) fn entry_point(&mut self, dir: [f64; 2]) -> [f64; 2] {
        let w = self.world;
        let p = [self.rng.range(w[0], w[2]), self.rng.range(w[1], w[3])];
        let mut t = f64::INFINITY;
        for a in 0..2 {
            if dir[a] > 1e-9 {
                t = t.min((p[a] - w[a]) / dir[a]);
            } else if dir[a] < -1e-9 {
                t = t.min((w[a + 2] - p[a]) / -dir[a]);
            }
        }
        let t = (t - 1.0).max(0.0);
        [p[0] - t * dir[0], p[1] - t * dir[1]]
    }

    /// Gives group `g` (whose people are already drawn) a speed, behaviour and position:
    /// anywhere in the world at the start, at the border for a replacement.
    pub(super) fn start_group(&mut self, g: &mut Group, initial: bool) {
        let c = self.cfg.clone();
        g.speed =
            (c.speed as f64 + c.speed_std as f64 * self.rng.normal()).max(0.1 * c.speed as f64);
        let w = self.world;
        let anywhere = |rng: &mut Rng| [rng.range(w[0], w[2]), rng.range(w[1], w[3])];
        let (behaviour, dir) = match g.kind {
            Kind::Static => (Behaviour::Static, [0.0, 0.0]),
            Kind::Flow => {
                let dir = self.flow_dir();
                (Behaviour::Flow { dir }, dir)
            }
            Kind::Wander => {
                let heading = self.random_heading();
                (
                    Behaviour::Wander { heading },
                    [heading.cos(), heading.sin()],
                )
            }
            Kind::Hotspot => {
                let spot = self.rng.below(self.spots.len());
                if initial && self.rng.chance(0.6) {
                    let r = c.hotspot_radius as f64 * self.rng.uniform().sqrt();
                    let a = self.random_heading();
                    let s = self.spots[spot];
                    g.pos = [s[0] + r * a.cos(), s[1] + r * a.sin()];
                    g.vel = [0.0; 2];
                    let left = self.rng.exponential(c.hotspot_dwell as f64);
                    let heading = self.random_heading();
                    g.behaviour = Behaviour::Dwell {
                        spot,
                        heading,
                        left,
                    };
                    return;
                }
                let h = self.random_heading();
                (Behaviour::Approach { spot }, [h.cos(), h.sin()])
            }
        };
        g.behaviour = behaviour;
        g.pos = if initial || g.kind == Kind::Static {
            anywhere(&mut self.rng)
        } else {
            self.entry_point(dir)
        };
        let v = g.speed * self.ref_height(g.pos[1]);
        g.vel = [dir[0] * v, dir[1] * v];
        if g.kind == Kind::Hotspot {
            g.vel = [0.0; 2];
        }
    }
}
