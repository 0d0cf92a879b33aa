//! Rolling-resistance sub-models.
//!
//! - `constant_torque` (EDEM type A): τ_i = −μ_r F_crit l_i ω̂_r, opposing the
//!   relative rolling velocity ω_r (ω_i − ω_j without its twist part). Near
//!   ω_r = 0 the constant torque would flip sign every step (chatter); the
//!   magnitude is therefore limited to the torque that stops ω_r within one step,
//!   I_red|ω_r|/dt, which leaves the sliding/rolling regime unchanged.
//! - `spring_dashpot` (elastic–plastic spring–dashpot, the "sds" of LAMMPS):
//!   rolling displacement ψ (history) grows by v_r dt, v_r = R*(ω_i − ω_j) × n;
//!   F_r = −k_r ψ − γ_r v_r capped at μ_r F_crit (plastic); τ_i = R* n × F_r, τ_j = −τ_i.

use super::super::vec3::Vec3;
use super::tangential::rotate_into_plane;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RollingModel {
    /// EDEM's constant directional torque (type A).
    #[default]
    ConstantTorque,
    /// Elastic–plastic spring–dashpot (LAMMPS `sds`).
    SpringDashpot,
    /// No rolling resistance.
    None,
}

/// Type A: torques on i and j. `w_roll` is the rolling part of ω_i − ω_j.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn constant_torque(
    w_roll: Vec3,
    mu_r: f64,
    f_crit: f64,
    l_i: f64,
    l_j: f64,
    i_red: f64,
    dt: f64,
) -> (Vec3, Vec3) {
    let w = w_roll.norm();
    if w == 0.0 {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    let dir = w_roll * (1.0 / w);
    let stop = i_red * w / dt;
    let ti = (mu_r * f_crit * l_i).min(stop);
    let tj = (mu_r * f_crit * l_j).min(stop);
    (dir * (-ti), dir * tj)
}

/// Spring–dashpot–slider: returns (τ_i, τ_j).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn spring_dashpot(
    history: &mut Vec3,
    n: Vec3,
    w_rel: Vec3,
    r_star: f64,
    k_r: f64,
    gamma_r: f64,
    cap: f64,
    dt: f64,
) -> (Vec3, Vec3) {
    let v_r = w_rel.cross(n) * r_star;
    let h = rotate_into_plane(*history, n) + v_r * dt;
    let mut f = h * (-k_r) - v_r * gamma_r;
    let f2 = f.norm2();
    if f2 > cap * cap {
        f = f * (cap / f2.sqrt());
        *history = if k_r > 0.0 {
            (f + v_r * gamma_r) * (-1.0 / k_r)
        } else {
            Vec3::ZERO
        };
    } else {
        *history = h;
    }
    let t = n.cross(f) * r_star;
    (t, -t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_torque_opposes_rolling_and_does_not_overshoot() {
        let w = Vec3::new(0.0, 2.0, 0.0);
        let (ti, tj) = constant_torque(w, 0.5, 1.0, 1e-3, 1e-3, 1e-9, 1e-6);
        assert!((ti.y + 0.5e-3).abs() < 1e-15 && (tj.y - 0.5e-3).abs() < 1e-15);
        let (ti, _) = constant_torque(Vec3::new(0.0, 1e-6, 0.0), 0.5, 1.0, 1e-3, 1e-3, 1e-9, 1e-6);
        assert!((ti.y + 1e-9).abs() < 1e-20, "limited to I|w|/dt: {ti:?}");
    }

    #[test]
    fn spring_dashpot_opposes_rolling() {
        let mut h = Vec3::ZERO;
        let n = Vec3::new(0.0, 0.0, 1.0);
        let (ti, tj) = spring_dashpot(
            &mut h,
            n,
            Vec3::new(0.0, 1.0, 0.0),
            1e-3,
            1000.0,
            0.1,
            1.0,
            1e-6,
        );
        assert!(ti.y < 0.0 && (ti + tj).norm() == 0.0);
    }
}
