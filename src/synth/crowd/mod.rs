//! The crowd: groups of people walking together in scene coordinates. Each group follows a
//! behaviour (standing still, walking one of the crossing flows, wandering with a slowly turning
//! heading, or heading for a density hot spot, lingering there and wandering off); its velocity
//! relaxes smoothly towards the behaviour's preferred velocity. A group that leaves the world
//! (the view plus an entry margin and the camera's reach) is replaced by a new group of the same
//! size and kind entering at the border, so the population is constant.

mod spawn;

use super::config::CrowdConfig;
use super::rng::{Rng, stream};

/// Relaxation time of a group's velocity towards its preferred velocity (seconds).
const VELOCITY_TAU: f64 = 0.6;
/// Heading random walk of wanderers (radians per sqrt(second)).
const TURN_RATE: f64 = 0.5;
/// Largest group.
const MAX_GROUP: usize = 6;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Static,
    Flow,
    Wander,
    Hotspot,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Behaviour {
    Static,
    Flow {
        dir: [f64; 2],
    },
    Wander {
        heading: f64,
    },
    Approach {
        spot: usize,
    },
    Dwell {
        spot: usize,
        heading: f64,
        left: f64,
    },
}

#[derive(Debug, Clone)]
struct Group {
    pos: [f64; 2],
    vel: [f64; 2],
    /// Walking speed in body heights per second.
    speed: f64,
    kind: Kind,
    behaviour: Behaviour,
    first: usize,
    size: usize,
}

/// One person: identity and body, placed relative to the group's anchor.
#[derive(Debug, Clone)]
struct Person {
    id: u64,
    height: f32,
    aspect: f32,
    offset: [f32; 2],
    phase: f32,
}

/// A person's body in scene coordinates for one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Body {
    pub id: u64,
    /// Index of the person's slot (reused by the person who replaces them).
    pub slot: usize,
    /// Box centre in scene pixels.
    pub centre: [f64; 2],
    /// Box width and height in scene pixels.
    pub size: [f64; 2],
}

/// The crowd's state.
#[derive(Debug, Clone)]
pub(crate) struct Crowd {
    cfg: CrowdConfig,
    dt: f64,
    view_h: f64,
    world: [f64; 4],
    spots: Vec<[f64; 2]>,
    groups: Vec<Group>,
    people: Vec<Person>,
    rng: Rng,
    next_id: u64,
    time: f64,
}

impl Crowd {
    /// `objects` people in view on average in a `width` x `height` view whose camera can see
    /// `reach` pixels beyond it on each side.
    pub fn new(
        cfg: &CrowdConfig,
        objects: usize,
        seed: u64,
        fps: f64,
        [width, height]: [f64; 2],
        reach: [f64; 2],
    ) -> Crowd {
        let max_scale = 1.0 + cfg.perspective as f64;
        let margin = 1.5 * cfg.max_height as f64 * max_scale + 2.0;
        let (mx, my) = (reach[0] + margin, reach[1] + margin);
        let world = [-mx, -my, width + mx, height + my];
        // A box is in view when it overlaps the image: its centre lies in the view widened by
        // half a mean box on each side. Walkers spread over the world; people drawn to hot
        // spots (which lie in view) count fully.
        let mean_h = (cfg.min_height + cfg.max_height) as f64 / 2.0;
        let seen = (width + cfg.aspect as f64 * mean_h) * (height + mean_h);
        let ratio = ((width + 2.0 * mx) * (height + 2.0 * my) / seen).max(1.0);
        let population = (objects as f64 * ratio).round() as usize;
        let mut rng = Rng::new(seed, stream::CROWD, 0);
        let n_spots = if cfg.hotspot_fraction > 0.0 {
            ((cfg.hotspots as f64 * width * height / (1920.0 * 1080.0)).round() as usize).max(1)
        } else {
            0
        };
        let spots = (0..n_spots)
            .map(|_| {
                [
                    rng.range(0.1 * width, 0.9 * width),
                    rng.range(0.1 * height, 0.9 * height),
                ]
            })
            .collect();
        let mut crowd = Crowd {
            cfg: cfg.clone(),
            dt: 1.0 / fps,
            view_h: height,
            world,
            spots,
            groups: Vec::new(),
            people: Vec::with_capacity(population),
            rng,
            next_id: 1,
            time: 0.0,
        };
        let mut in_view = 0.0;
        while in_view < objects as f64 - 0.5 && crowd.people.len() < population {
            let extra = crowd.rng.poisson(cfg.mean_group_size as f64 - 1.0);
            let kind = crowd.draw_kind();
            let weight = if kind == Kind::Hotspot {
                1.0
            } else {
                1.0 / ratio
            };
            let room = ((objects as f64 - in_view) / weight).ceil().max(1.0) as usize;
            let size = (1 + extra)
                .min(MAX_GROUP)
                .min(population - crowd.people.len())
                .min(room);
            in_view += size as f64 * weight;
            let first = crowd.people.len();
            for k in 0..size {
                let p = crowd.new_person(k, size);
                crowd.people.push(p);
            }
            let mut g = Group {
                pos: [0.0; 2],
                vel: [0.0; 2],
                speed: 0.0,
                kind,
                behaviour: Behaviour::Static,
                first,
                size,
            };
            crowd.start_group(&mut g, true);
            crowd.groups.push(g);
        }
        crowd
    }
    /// The body height in scene pixels of an average person at row `y`.
    fn ref_height(&self, y: f64) -> f64 {
        (self.cfg.min_height + self.cfg.max_height) as f64 / 2.0 * self.scale(y)
    }

    /// Advances the crowd by one frame.
    pub fn step(&mut self) {
        self.time += self.dt;
        let (dt, radius) = (self.dt, self.cfg.hotspot_radius as f64);
        let relax = (dt / VELOCITY_TAU).min(1.0);
        let turn = TURN_RATE * dt.sqrt();
        let mut groups = std::mem::take(&mut self.groups);
        for g in &mut groups {
            let v = g.speed * self.ref_height(g.pos[1]);
            let pref = match &mut g.behaviour {
                Behaviour::Static => continue,
                Behaviour::Flow { dir } => [dir[0] * v, dir[1] * v],
                Behaviour::Wander { heading } => {
                    *heading += turn * self.rng.normal();
                    [heading.cos() * v, heading.sin() * v]
                }
                Behaviour::Approach { spot } => {
                    let s = self.spots[*spot];
                    let to = [s[0] - g.pos[0], s[1] - g.pos[1]];
                    let d = to[0].hypot(to[1]).max(1e-9);
                    if d < 0.7 * radius {
                        let left = self.rng.exponential(self.cfg.hotspot_dwell as f64);
                        let heading = self.rng.range(0.0, std::f64::consts::TAU);
                        g.behaviour = Behaviour::Dwell {
                            spot: *spot,
                            heading,
                            left,
                        };
                    }
                    [to[0] / d * v, to[1] / d * v]
                }
                Behaviour::Dwell {
                    spot,
                    heading,
                    left,
                } => {
                    *heading += 2.0 * turn * self.rng.normal();
                    *left -= dt;
                    let s = self.spots[*spot];
                    let to = [s[0] - g.pos[0], s[1] - g.pos[1]];
                    let d = to[0].hypot(to[1]).max(1e-9);
                    let pull = if d > radius { 0.5 * v / d } else { 0.0 };
                    let pref = [
                        0.2 * v * heading.cos() + pull * to[0],
                        0.2 * v * heading.sin() + pull * to[1],
                    ];
                    if *left <= 0.0 {
                        g.behaviour = Behaviour::Wander { heading: *heading };
                    }
                    pref
                }
            };
            for ((vel, pos), target) in g.vel.iter_mut().zip(&mut g.pos).zip(pref) {
                *vel += (target - *vel) * relax;
                *pos += *vel * dt;
            }
            let w = self.world;
            if g.pos[0] < w[0] || g.pos[0] > w[2] || g.pos[1] < w[1] || g.pos[1] > w[3] {
                for k in 0..g.size {
                    self.people[g.first + k] = self.new_person(k, g.size);
                }
                self.start_group(g, false);
            }
        }
        self.groups = groups;
    }

    /// Every person's body for the current frame, in slot order.
    pub fn bodies(&self, out: &mut Vec<Body>) {
        out.clear();
        for g in &self.groups {
            let moving = g.kind != Kind::Static;
            for slot in g.first..g.first + g.size {
                let p = &self.people[slot];
                let base_y = g.pos[1] + p.offset[1] as f64;
                let s = self.scale(base_y);
                let h = p.height as f64 * s;
                // A small lateral sway of walkers (about one stride per second).
                let sway = if moving {
                    0.02 * h * (p.phase as f64 + std::f64::consts::TAU * self.time).sin()
                } else {
                    0.0
                };
                let foot = [g.pos[0] + p.offset[0] as f64 * s + sway, base_y];
                out.push(Body {
                    id: p.id,
                    slot,
                    centre: [foot[0], foot[1] - h / 2.0],
                    size: [h * p.aspect as f64, h],
                });
            }
        }
    }

    /// Number of people (in and out of view).
    #[cfg(test)]
    pub fn population(&self) -> usize {
        self.people.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn population_is_constant_and_people_move_smoothly() {
        let cfg = CrowdConfig::default();
        let mut crowd = Crowd::new(&cfg, 300, 1, 30.0, [1920.0, 1080.0], [0.0, 0.0]);
        let n = crowd.population();
        assert!(n > 300, "the margin is populated too ({n})");
        let mut prev = Vec::new();
        crowd.bodies(&mut prev);
        let mut cur = Vec::new();
        let (mut replaced, mut moved) = (0, 0);
        for _ in 0..300 {
            crowd.step();
            crowd.bodies(&mut cur);
            assert_eq!(cur.len(), n);
            for (a, b) in prev.iter().zip(&cur) {
                if a.id != b.id {
                    replaced += 1;
                    continue;
                }
                let d = (a.centre[0] - b.centre[0]).hypot(a.centre[1] - b.centre[1]);
                // Walking is at most a few pixels a frame.
                assert!(d < 12.0, "person {} jumped {d} px", a.id);
                moved += usize::from(d > 0.1);
            }
            std::mem::swap(&mut prev, &mut cur);
        }
        assert!(replaced > 20, "people leave and enter ({replaced})");
        assert!(moved > 100 * n, "most people walk ({moved})");
    }
}
