//! The neighbour list and the particle–wall candidates: rebuilt when a
//! particle or a wall moved more than half the skin, slots reordered by cell,
//! every contact history carried over to its new index.

use super::*;
use crate::dem::particles::ParticleInit;

impl Simulation {
    /// Rebuilds the neighbour list (reordering slots by cell if configured) and
    /// carries every contact's history over.
    pub(super) fn rebuild(&mut self) {
        self.rebuild_keeping(None);
    }

    /// [`rebuild`](Self::rebuild), dropping the slots where `keep` is false.
    pub(super) fn rebuild_keeping(&mut self, keep: Option<&[bool]>) {
        let n_old = self.state.particles.len();
        let s = &mut self.scratch;
        std::mem::swap(&mut s.old_nl, &mut self.state.nl);
        self.state.nl.skin = self.config.skin;
        self.state.nl.builds = s.old_nl.builds;
        if self.config.reorder {
            self.state.nl.cell_order(
                &self.state.particles.pos,
                &self.state.particles.radius,
                self.reach,
                &mut s.perm,
            );
        } else {
            s.perm.clear();
            s.perm.extend(0..n_old as u32);
        }
        if let Some(keep) = keep {
            s.perm.retain(|&o| keep[o as usize]);
        }
        if self.config.reorder || keep.is_some() {
            self.state.particles.permute(&s.perm, &mut s.permute);
        }
        self.state.nl.build(
            &self.state.particles.pos,
            &self.state.particles.radius,
            self.reach,
        );
        // carry pair history over: new pair (i, j) was old (perm[i], perm[j])
        std::mem::swap(&mut s.hist, &mut self.state.pair_hist);
        self.state.pair_hist.clear();
        self.state
            .pair_hist
            .resize(self.state.nl.len(), ContactHistory::default());
        let old = &s.old_nl;
        // slots at or past the old list's count are particles added since
        // (no history); the others are the slots the old list was built on
        let n_listed = old.row_start.len().saturating_sub(1) as u32;
        if !s.hist.is_empty() && n_listed as usize <= n_old {
            for k in 0..self.state.nl.len() {
                let (oi, oj) = (
                    s.perm[self.state.nl.pair_i[k] as usize],
                    s.perm[self.state.nl.pair_j[k] as usize],
                );
                if oi >= n_listed || oj >= n_listed {
                    continue;
                }
                let (a, b, swapped) = if oi < oj {
                    (oi, oj, false)
                } else {
                    (oj, oi, true)
                };
                if let Some(ko) = old.find(a, b) {
                    let h = s.hist[ko];
                    self.state.pair_hist[k] = if swapped { h.swapped() } else { h };
                }
            }
        }
        s.inv.clear();
        self.size_workspace();
        self.rebuild_wall_candidates();
        self.state.forces_valid = false;
    }

    /// Splits the pair pass into one task per thread of the pool it runs in
    /// (one for small systems) and sizes the task accumulators.
    pub(super) fn size_workspace(&mut self) {
        let n = self.state.particles.len();
        self.tasks = if self.state.nl.len() < 2 * CHUNK {
            // small systems are not worth splitting
            1
        } else {
            rayon::current_num_threads().max(1)
        };
        self.acc.clear();
        self.acc.resize(self.tasks * n, Acc::default());
    }

    /// Lists the walls each particle may touch before the next rebuild and
    /// carries the wall-contact history over (slots may have been permuted).
    pub(super) fn rebuild_wall_candidates(&mut self) {
        let n = self.state.particles.len();
        let s = &mut self.scratch;
        std::mem::swap(&mut s.wc_start, &mut self.state.wc_start);
        std::mem::swap(&mut s.wc_wall, &mut self.state.wc_wall);
        std::mem::swap(&mut s.wc_hist, &mut self.state.wc_hist);
        // the previous candidates, indexed by the slots before `s.perm`
        let have_old = !s.wc_start.is_empty();
        self.state.wc_start.clear();
        self.state.wc_wall.clear();
        self.state.wc_hist.clear();
        self.state.wc_tri_start.clear();
        self.state.wc_tris.clear();
        let reach = self.reach + self.config.skin;
        let p = &self.state.particles;
        s.wc_near.clear();
        for i in 0..n {
            self.state.wc_start.push(self.state.wc_wall.len() as u32);
            for (w, wall) in self.state.walls.iter().enumerate() {
                // a mesh wall's triangles within reach + skin: all the
                // particle can touch before the next rebuild (the particle
                // and the wall each move less than half the skin till then);
                // a candidate when there are any (a contact within reach
                // needs a triangle within it)
                let t0 = self.state.wc_tris.len();
                if wall.multi_contact() {
                    wall.triangles_near(p.pos[i], p.radius[i] + reach, &mut self.state.wc_tris);
                    if self.state.wc_tris.len() == t0 {
                        continue;
                    }
                } else if wall.contact(p.pos[i], p.radius[i], reach).is_none() {
                    continue;
                }
                self.state.wc_tri_start.push(t0 as u32);
                let mut h = WallHist::default();
                let o = s.perm[i] as usize;
                if have_old && o + 1 < s.wc_start.len() {
                    let (a, b) = (s.wc_start[o] as usize, s.wc_start[o + 1] as usize);
                    if let Some(k) = s.wc_wall[a..b].iter().position(|&x| x as usize == w) {
                        h = s.wc_hist[a + k];
                    }
                }
                self.state.wc_wall.push(w as u16);
                self.state.wc_hist.push(h);
            }
        }
        self.state.wc_start.push(self.state.wc_wall.len() as u32);
        self.state
            .wc_tri_start
            .push(self.state.wc_tris.len() as u32);
        self.state.wc_out.clear();
        self.state
            .wc_out
            .resize(self.state.wc_wall.len(), Acc::default());
        self.state.wall_ref.clear();
        self.state
            .wall_ref
            .extend(self.state.walls.iter().map(|w| *w.pose()));
        // the corners of the particles' bounding box probe how far a wall moved
        self.state.probe_ref.clear();
        if n > 0 {
            let (mut lo, mut hi) = (p.pos[0], p.pos[0]);
            for x in &p.pos {
                lo = Vec3::new(lo.x.min(x.x), lo.y.min(x.y), lo.z.min(x.z));
                hi = Vec3::new(hi.x.max(x.x), hi.y.max(x.y), hi.z.max(x.z));
            }
            for k in 0..8 {
                let pick = |bit: usize, a: f64, b: f64| if k & bit == 0 { a } else { b };
                self.state.probe_ref.push(Vec3::new(
                    pick(1, lo.x, hi.x),
                    pick(2, lo.y, hi.y),
                    pick(4, lo.z, hi.z),
                ));
            }
        }
        self.wall_slack();
    }

    /// Whether the neighbour list or the wall candidates may miss a contact
    /// by the next force computation, so that they must be rebuilt.
    ///
    /// First the plain test: no particle moved half the skin and no wall
    /// moved half the skin where the particles are. When that fails the
    /// lists may still hold, because what they depend on is relative:
    /// - a pair's distance is the same in any rigid frame, so the pair list
    ///   holds while every particle moved less than half the skin in one
    ///   frame: the world's, or that of a moving wall (paste turning with
    ///   the vice has hardly moved in the vice's frame);
    /// - a wall's candidates were listed within reach + skin, so they hold
    ///   while every particle moved less than the skin relative to that wall
    ///   (its displacement in the wall's body frame), or less than the wall's
    ///   larger slack when no particle was near it (a press plate lifted
    ///   clear).
    ///
    /// Both are measured exactly from the positions and poses of the last
    /// rebuild, so the same contacts are found, only fewer rebuilds made.
    pub(super) fn lists_stale(&mut self) -> bool {
        let pos = &self.state.particles.pos;
        if !(self.state.nl.needs_rebuild(pos) || self.walls_moved()) {
            return false;
        }
        let refp = self.state.nl.ref_pos();
        let walls = &self.state.walls;
        if refp.len() != pos.len()
            || self.state.wall_slack.len() != walls.len()
            || self.state.wall_ref.len() != walls.len()
        {
            return true;
        }
        let half2 = 0.25 * self.config.skin * self.config.skin;
        let world = pos
            .iter()
            .zip(refp)
            .map(|(p, r)| (*p - *r).norm2())
            .fold(0.0, f64::max);
        let mut pairs_hold = world <= half2;
        let d2 = &mut self.scratch.wall_d2;
        d2.clear();
        for (w, wall) in walls.iter().enumerate() {
            let (now, old) = (wall.pose(), &self.state.wall_ref[w]);
            let dw = if now == old {
                // an unmoved wall's frame is the world's turned: the same lengths
                world
            } else if let Some(k) =
                (0..w).find(|&k| walls[k].pose() == now && self.state.wall_ref[k] == *old)
            {
                // walls moving together (the vice's) share their frame
                d2[k]
            } else {
                pos.iter()
                    .zip(refp)
                    .map(|(p, r)| (now.to_body(*p) - old.to_body(*r)).norm2())
                    .fold(0.0, f64::max)
            };
            d2.push(dw);
            let slack = self.state.wall_slack[w];
            if dw > slack * slack {
                return true;
            }
            pairs_hold |= dw <= half2;
        }
        !pairs_hold
    }

    /// Each wall's slack for [`Self::lists_stale`]: the skin for a wall with
    /// candidates or whose distance is not exact far from it; for a plane or a
    /// plate without candidates, the nearest particle's gap less the reach.
    fn wall_slack(&mut self) {
        let skin = self.config.skin;
        let has = &mut self.scratch.wall_has;
        has.clear();
        has.resize(self.state.walls.len(), false);
        for &w in &self.state.wc_wall {
            has[w as usize] = true;
        }
        let p = &self.state.particles;
        // refilled in place: no allocation per rebuild
        let mut slack = std::mem::take(&mut self.state.wall_slack);
        slack.clear();
        slack.extend(self.state.walls.iter().zip(has.iter()).map(|(wall, &has)| {
            if has || !wall.gap_is_exact() {
                return skin;
            }
            let nearest = p
                .pos
                .iter()
                .zip(&p.radius)
                .map(|(&x, &r)| wall.gap(x, r).unwrap_or(0.0))
                .fold(f64::INFINITY, f64::min);
            (nearest - self.reach).max(skin)
        }));
        self.state.wall_slack = slack;
    }

    /// True when a wall surface near the particles moved more than half the skin
    /// since the last rebuild (translation and rotation alike).
    pub(super) fn walls_moved(&self) -> bool {
        let lim = 0.25 * self.config.skin * self.config.skin;
        self.state
            .walls
            .iter()
            .zip(&self.state.wall_ref)
            .any(|(w, old)| {
                let now = w.pose();
                now != old
                    && self
                        .state
                        .probe_ref
                        .iter()
                        .any(|&c| (now.to_world(old.to_body(c)) - c).norm2() > lim)
            })
    }

    /// Adds particles (a factory's batch) and rebuilds the lists; the
    /// contacts already there keep their history. New materials and a larger
    /// radius than any before extend the coefficient tables and the reach.
    pub fn add_particles(
        &mut self,
        new: impl IntoIterator<Item = ParticleInit>,
    ) -> Result<usize, SimError> {
        let before = self.state.particles.len();
        let rmax = self
            .state
            .particles
            .radius
            .iter()
            .cloned()
            .fold(0.0, f64::max);
        let new: Vec<ParticleInit> = new.into_iter().collect();
        // all checked before any is added: a refused batch changes nothing
        for (k, p) in new.iter().enumerate() {
            let at = format!("particles[{}]", before + k);
            if !(p.pos.is_finite() && p.radius.is_finite() && p.radius > 0.0) {
                return Err(SimError::Invalid(FieldError::new(
                    at,
                    "position and radius must be finite, radius > 0",
                )));
            }
            if p.material as usize >= self.n_mat {
                return Err(SimError::Invalid(FieldError::new(
                    format!("{at}.material"),
                    "is not a material of the set",
                )));
            }
        }
        for p in new {
            self.state.particles.push(p);
        }
        let added = self.state.particles.len() - before;
        if added == 0 {
            return Ok(0);
        }
        let p = &self.state.particles;
        // a material in use has its self-pair coefficients in the table
        let n_mat = self.n_mat;
        let unseen = p.material[before..]
            .iter()
            .any(|&m| self.coeffs[m as usize * (n_mat + 1)].is_none());
        if unseen || p.radius[before..].iter().any(|&r| r > rmax) {
            let (coeffs, wall_coeffs, reach) = Self::tables(&self.materials, &self.state)?;
            (self.coeffs, self.wall_coeffs) = (coeffs, wall_coeffs);
            self.reach = self.reach.max(reach);
        }
        self.rebuild_keeping(None);
        self.state.counters.neighbor_builds += 1;
        Ok(added)
    }

    /// Removes the particles for which `remove(particles, slot)` is true and
    /// returns their (id, mass); contacts of the others keep their history.
    pub fn remove_particles(
        &mut self,
        remove: impl Fn(&Particles, usize) -> bool,
    ) -> Vec<(u32, f64)> {
        let p = &self.state.particles;
        let keep: Vec<bool> = (0..p.len()).map(|i| !remove(p, i)).collect();
        let gone: Vec<(u32, f64)> = (0..p.len())
            .filter(|&i| !keep[i])
            .map(|i| (p.id[i], p.mass[i]))
            .collect();
        if !gone.is_empty() {
            self.rebuild_keeping(Some(&keep));
            self.state.counters.neighbor_builds += 1;
        }
        gone
    }
}
