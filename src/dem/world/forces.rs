//! The force passes (per pair, per particle–wall candidate, per particle; no
//! locks, fixed summation order), the half-step kick and drift, and the
//! contact kernels that turn a pair's geometry into a [`ContactInput`].

use super::*;
use crate::dem::walls::shapes::tape::Foot;
use crate::dem::walls::NearTris;

impl Simulation {
    pub(super) fn chunk(&self, n: usize) -> usize {
        // small systems run inline: one chunk, no task overhead
        if n < 2 * CHUNK {
            n.max(1)
        } else {
            CHUNK
        }
    }

    pub(super) fn kick(&mut self, h: f64) {
        let p = &mut self.state.particles;
        let c = if p.len() < 2 * CHUNK {
            p.len().max(1)
        } else {
            CHUNK
        };
        p.vel
            .par_chunks_mut(c)
            .zip(p.omega.par_chunks_mut(c))
            .enumerate()
            .for_each(|(ci, (v, w))| {
                let base = ci * c;
                for k in 0..v.len() {
                    let i = base + k;
                    if p.motion[i] == Motion::Free {
                        v[k] += p.force[i] * (h * p.inv_mass[i]);
                        w[k] += p.torque[i] * (h * p.inv_inertia[i]);
                    }
                }
            });
    }

    pub(super) fn drift(&mut self, dt: f64) {
        let p = &mut self.state.particles;
        let c = if p.len() < 2 * CHUNK {
            p.len().max(1)
        } else {
            CHUNK
        };
        p.pos
            .par_chunks_mut(c)
            .zip(p.vel.par_chunks(c))
            .for_each(|(x, v)| {
                for k in 0..x.len() {
                    x[k] += v[k] * dt;
                }
            });
    }

    /// Computes all forces and torques at the current state.
    pub fn compute_forces(&mut self) {
        let dt = self.config.dt;
        let damp_dt = match self.config.damping_integration {
            DampingIntegration::Implicit => dt,
            DampingIntegration::Explicit => 0.0,
        };
        // the slow relaxations' step: dt, or more where the hold's creep is sped up
        let st = StepTimes {
            dt,
            damp_dt,
            creep_dt: dt * self.creep_speedup,
        };
        let n_mat = self.n_mat;
        let n = self.state.particles.len();
        if n == 0 {
            self.state.forces_valid = true;
            return;
        }
        let mut clock = self.profile.parts.is_some().then(Instant::now);
        // Pass 1, per pair: the pair list is cut into `tasks` contiguous ranges;
        // task t adds its pairs' forces into its own accumulator t (fixed order),
        // so no locks or atomics are needed and a given thread count always
        // gives the same sums, bit for bit.
        let np = self.state.nl.len();
        let per_task = np.div_ceil(self.tasks).max(1);
        {
            let p = &self.state.particles;
            let nl = &self.state.nl;
            let coeffs = &self.coeffs;
            self.acc
                .par_chunks_mut(n)
                .for_each(|a| a.fill(Acc::default()));
            self.state
                .pair_hist
                .par_chunks_mut(per_task)
                .zip(self.acc.par_chunks_mut(n))
                .enumerate()
                .for_each(|(t, (hs, acc))| {
                    let base = t * per_task;
                    for (k, h) in hs.iter_mut().enumerate() {
                        let (i, j) = (nl.pair_i[base + k] as usize, nl.pair_j[base + k] as usize);
                        if let Some(o) = pair_contact(p, coeffs, n_mat, i, j, st, h) {
                            acc[i].f += o.force;
                            acc[i].t += o.torque_i;
                            acc[j].f -= o.force;
                            acc[j].t += o.torque_j;
                        }
                    }
                });
        }
        self.profile.lap(&mut clock, |p| &mut p.pairs_s);
        // Pass 2, per particle–wall candidate: each writes its own output slot.
        {
            let motion = &mut self.scratch.wall_motion;
            motion.clear();
            motion.extend(self.state.walls.iter().map(|w| w.motion()));
            let motion = &self.scratch.wall_motion;
            let p = &self.state.particles;
            let walls = &self.state.walls;
            let wall_coeffs = &self.wall_coeffs;
            let reach = self.reach;
            let wc_owner = &self.state.wc_start;
            let wc_wall = &self.state.wc_wall;
            let (tri_start, tris) = (&self.state.wc_tri_start, &self.state.wc_tris);
            let listed = tri_start.len() == wc_wall.len() + 1;
            let m = self.state.wc_hist.len();
            let cw = self.chunk(m);
            // each mesh candidate's triangles near where its particle is
            // (a cache, made afresh after each rebuild); without mesh walls
            // a placeholder per chunk, unused
            let cached = listed && walls.iter().any(|w| w.multi_contact());
            let near_cache = &mut self.scratch.wc_near;
            let (len, chunk) = if cached { (m, cw) } else { (m.div_ceil(cw), 1) };
            near_cache.resize(len, NearTris::NONE);
            let margin = NEAR_MARGIN * self.config.skin;
            // owner of candidate k: found by walking wc_start alongside k
            self.state
                .wc_hist
                .par_chunks_mut(cw)
                .zip(self.state.wc_out.par_chunks_mut(cw))
                .zip(near_cache.par_chunks_mut(chunk))
                .enumerate()
                .for_each(|(ci, ((hs, outs), nears))| {
                    let base = ci * cw;
                    let mut i = wc_owner.partition_point(|&s| s as usize <= base) - 1;
                    for (k, (h, out)) in hs.iter_mut().zip(outs.iter_mut()).enumerate() {
                        let kk = base + k;
                        while wc_owner[i + 1] as usize <= kk {
                            i += 1;
                        }
                        let w = wc_wall[kk] as usize;
                        let near = cached.then(|| {
                            let t = &tris[tri_start[kk] as usize..tri_start[kk + 1] as usize];
                            (t, margin, &mut nears[k])
                        });
                        *out = wall_contact(
                            p,
                            &walls[w],
                            &motion[w],
                            &wall_coeffs[w],
                            i,
                            reach,
                            st,
                            h,
                            near,
                        );
                    }
                });
        }
        self.profile.lap(&mut clock, |p| &mut p.walls_s);
        // Pass 3, per particle: the task accumulators in order, walls, gravity.
        let c = self.chunk(n);
        let g = self.config.gravity;
        let p = &mut self.state.particles;
        let (mass, motion) = (&p.mass, &p.motion);
        let acc = &self.acc;
        let tasks = self.tasks;
        let wc_start = &self.state.wc_start;
        let wc_out = &self.state.wc_out;
        p.force
            .par_chunks_mut(c)
            .zip(p.torque.par_chunks_mut(c))
            .enumerate()
            .for_each(|(ci, (fs, ts))| {
                let base = ci * c;
                for k in 0..fs.len() {
                    let i = base + k;
                    let mut f = if motion[i] == Motion::Free {
                        g * mass[i]
                    } else {
                        Vec3::ZERO
                    };
                    let mut t = Vec3::ZERO;
                    for a in acc[i..].iter().step_by(n).take(tasks) {
                        f += a.f;
                        t += a.t;
                    }
                    for o in &wc_out[wc_start[i] as usize..wc_start[i + 1] as usize] {
                        f += o.f;
                        t += o.t;
                    }
                    fs[k] = f;
                    ts[k] = t;
                }
            });
        self.profile.lap(&mut clock, |p| &mut p.sum_s);
        self.state.forces_valid = true;
    }

    /// Total force that the particles exert on wall `w` (sum of reactions).
    pub fn wall_reaction(&self, w: usize) -> Vec3 {
        let mut f = Vec3::ZERO;
        for (o, &ww) in self.state.wc_out.iter().zip(&self.state.wc_wall) {
            if ww as usize == w {
                f -= o.f;
            }
        }
        f
    }

    /// Contact statistics at the current state.
    pub fn contact_stats(&self) -> ContactStats {
        let pp = self.state.pair_hist.iter().filter(|h| h.touching).count();
        let pw = self
            .state
            .wc_hist
            .iter()
            .map(|h| {
                h.slot[..h.n as usize]
                    .iter()
                    .filter(|s| s.h.touching)
                    .count()
            })
            .sum();
        let n = self.state.particles.len().max(1) as f64;
        ContactStats {
            particle_contacts: pp,
            wall_contacts: pw,
            coordination_number: 2.0 * pp as f64 / n,
            neighbor_pairs: self.state.nl.len(),
        }
    }

    /// Neighbour-list builds so far (including the initial one).
    pub fn neighbor_builds(&self) -> u64 {
        self.state.nl.builds
    }

    /// Bytes held per particle by the engine (particles, pair and wall state).
    pub fn bytes_per_particle(&self) -> f64 {
        let n = self.state.particles.len().max(1) as f64;
        let pairs = self.state.nl.len() as f64;
        let per_pair =
            (8 + std::mem::size_of::<ContactHistory>() + std::mem::size_of::<ContactOutput>() + 4)
                as f64;
        let per_wall = (2 + std::mem::size_of::<WallHist>() + std::mem::size_of::<Acc>()) as f64;
        let walls = per_wall * self.state.wc_wall.len() as f64 / n
            + 4.0
            + 4.0 * (self.state.wc_tri_start.len() + self.state.wc_tris.len()) as f64 / n;
        let acc = (self.tasks * std::mem::size_of::<Acc>()) as f64;
        Particles::bytes_per_particle() as f64 + 24.0 + acc + walls + per_pair * pairs / n
    }
}

/// The contact history of one particle–wall candidate: one slot per contact
/// (analytic walls use slot 0 only; a mesh wall may touch a particle at a few
/// places at once). A mesh contact keeps its history from step to step when it
/// stays on the same flat patch, or else when its normal turned by less than
/// [`CARRY_COS`] (rolling over an edge from one face to the next).
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub(super) struct WallHist {
    n: u8,
    slot: [WallSlot; MAX_WALL_CONTACTS],
    /// Where the ribbed tape's closest-point search ended last step.
    #[serde(default)]
    foot: Foot,
}

#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
struct WallSlot {
    h: ContactHistory,
    normal: Vec3,
    key: u32,
}

/// cos 30°: the largest turn of a contact normal in one step that still counts
/// as the same contact moving on (a step moves a contact point by far less).
const CARRY_COS: f64 = 0.866;

/// How far (in skins) a particle may move relative to a mesh wall before its
/// near-triangle cache is made again (see `WallState::contacts_near`): small
/// keeps the cache to the few triangles under the particle, and a resting or
/// sliding particle moves it rarely.
const NEAR_MARGIN: f64 = 0.125;

/// Force and torque accumulated on one particle by one task.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub(super) struct Acc {
    pub(super) f: Vec3,
    pub(super) t: Vec3,
}

/// Contact counts at one instant.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct ContactStats {
    pub particle_contacts: usize,
    pub wall_contacts: usize,
    /// Mean particle–particle contacts per particle (2·pairs/N).
    pub coordination_number: f64,
    pub neighbor_pairs: usize,
}

/// The steps one contact's laws take: the motion's `dt`, the implicit
/// dashpots' `damp_dt` (0: explicit) and the slow relaxations' `creep_dt`
/// (`dt` × [`Simulation::creep_speedup`]).
#[derive(Debug, Clone, Copy)]
struct StepTimes {
    dt: f64,
    damp_dt: f64,
    creep_dt: f64,
}

/// The contact law between particle `i` and a wall (one candidate, all its contacts).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn wall_contact(
    p: &Particles,
    wall: &WallState,
    motion: &WallMotion,
    coeffs: &[Option<PairCoeffs>],
    i: usize,
    reach: f64,
    st: StepTimes,
    wh: &mut WallHist,
    near: Option<(&[u32], f64, &mut NearTris)>,
) -> Acc {
    let r = p.radius[i];
    if !wall.multi_contact() {
        let Some(geo) = wall.contact_from(p.pos[i], r, reach, &mut wh.foot) else {
            // only slot 0 is used; slots past `n` are never read
            wh.n = 0;
            wh.slot[0].h = ContactHistory::default();
            return Acc::default();
        };
        wh.n = 1;
        wh.slot[0].normal = geo.n;
        return wall_law(p, motion, coeffs, i, &geo, st, &mut wh.slot[0].h);
    }
    let mut geo = [WallContactGeom::default(); MAX_WALL_CONTACTS];
    let m = match near {
        Some((listed, margin, cache)) => {
            wall.contacts_near(p.pos[i], r, reach, listed, margin, cache, &mut geo)
        }
        None => wall.contacts_among(p.pos[i], r, reach, None, &mut geo),
    };
    let old = *wh;
    let mut used = [false; MAX_WALL_CONTACTS];
    let mut acc = Acc::default();
    for (k, g) in geo.iter().take(m).enumerate() {
        let olds = &old.slot[..old.n as usize];
        let pick = olds
            .iter()
            .enumerate()
            .position(|(s, o)| !used[s] && o.key == g.key)
            .or_else(|| {
                let mut best = None;
                let mut best_cos = CARRY_COS;
                for (s, o) in olds.iter().enumerate() {
                    let c = o.normal.dot(g.n);
                    if !used[s] && c > best_cos {
                        best = Some(s);
                        best_cos = c;
                    }
                }
                best
            });
        let mut h = match pick {
            Some(s) => {
                used[s] = true;
                old.slot[s].h
            }
            None => ContactHistory::default(),
        };
        let o = wall_law(p, motion, coeffs, i, g, st, &mut h);
        acc.f += o.f;
        acc.t += o.t;
        wh.slot[k] = WallSlot {
            h,
            normal: g.n,
            key: g.key,
        };
    }
    wh.n = m as u8;
    acc
}

/// The contact law of one particle–wall contact.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn wall_law(
    p: &Particles,
    wall: &WallMotion,
    coeffs: &[Option<PairCoeffs>],
    i: usize,
    geo: &WallContactGeom,
    st: StepTimes,
    h: &mut ContactHistory,
) -> Acc {
    let r = p.radius[i];
    let Some(cf) = &coeffs[p.material[i] as usize] else {
        return Acc::default();
    };
    let plane = geo.wall_radius.is_infinite();
    let r_star = if plane {
        r
    } else {
        r * geo.wall_radius / (r + geo.wall_radius)
    };
    let l_i = if plane {
        r - geo.delta
    } else {
        r - 0.5 * geo.delta
    };
    let n = geo.n;
    let cp = p.pos[i] - n * l_i;
    let inp = ContactInput {
        n,
        delta: geo.delta,
        r_star,
        m_star: p.mass[i],
        inv_m_tangential: p.inv_mass[i] + l_i * l_i * p.inv_inertia[i],
        damp_dt: st.damp_dt,
        i_red: p.inertia[i],
        l_i,
        l_j: 0.0,
        v_rel: p.vel[i] - p.omega[i].cross(n) * l_i - wall.velocity_at(cp),
        w_rel: p.omega[i] - wall.angular_velocity(),
        dt: st.dt,
        creep_dt: st.creep_dt,
    };
    match interact(cf, &inp, h) {
        Some(o) => Acc {
            f: o.force,
            t: o.torque_i,
        },
        None => Acc::default(),
    }
}

/// The particle–particle contact law for one listed pair; `None` when the pair
/// neither touched before nor touches now.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_contact(
    p: &Particles,
    coeffs: &[Option<PairCoeffs>],
    n_mat: usize,
    i: usize,
    j: usize,
    st: StepTimes,
    h: &mut ContactHistory,
) -> Option<ContactOutput> {
    let d = p.pos[i] - p.pos[j];
    let (ri, rj) = (p.radius[i], p.radius[j]);
    let rsum = ri + rj;
    let dist2 = d.norm2();
    if !h.touching && dist2 > rsum * rsum {
        return None;
    }
    let Some(c) = &coeffs[p.material[i] as usize * n_mat + p.material[j] as usize] else {
        return None;
    };
    let dist = dist2.sqrt();
    let n = d * (1.0 / dist);
    let delta = rsum - dist;
    let (mi, mj) = (p.mass[i], p.mass[j]);
    let (ii, ij) = (p.inertia[i], p.inertia[j]);
    let l_i = ri - 0.5 * delta;
    let l_j = rj - 0.5 * delta;
    let (wi, wj) = (p.omega[i], p.omega[j]);
    let inp = ContactInput {
        n,
        delta,
        r_star: ri * rj / rsum,
        m_star: mi * mj / (mi + mj),
        inv_m_tangential: p.inv_mass[i]
            + p.inv_mass[j]
            + l_i * l_i * p.inv_inertia[i]
            + l_j * l_j * p.inv_inertia[j],
        damp_dt: st.damp_dt,
        i_red: ii * ij / (ii + ij),
        l_i,
        l_j,
        v_rel: p.vel[i] - p.vel[j] - (wi * l_i + wj * l_j).cross(n),
        w_rel: wi - wj,
        dt: st.dt,
        creep_dt: st.creep_dt,
    };
    Some(interact(c, &inp, h).unwrap_or_default())
}
