//! Reads the particle section of a LAMMPS data file (`atom_style sphere`:
//! `id type diameter density x y z [ix iy iz]`, optional `Velocities`:
//! `id vx vy vz wx wy wz`), SI units. Pure: takes the text, returns particles.

use super::vec3::Vec3;

#[derive(Debug, Clone, PartialEq)]
pub struct DataAtom {
    pub id: u64,
    pub diameter: f64,
    pub density: f64,
    pub pos: Vec3,
    pub vel: Vec3,
    pub omega: Vec3,
}

#[derive(Debug, Clone, PartialEq)]
pub struct DataFile {
    pub atoms: Vec<DataAtom>,
    pub lo: Vec3,
    pub hi: Vec3,
}

/// Parses a LAMMPS data file; errors name the line.
pub fn parse(text: &str) -> Result<DataFile, String> {
    let mut atoms: Vec<DataAtom> = Vec::new();
    let (mut lo, mut hi) = (Vec3::ZERO, Vec3::ZERO);
    let mut section = "";
    let mut index: std::collections::HashMap<u64, usize> = Default::default();
    let num = |s: &str, line: usize| {
        s.parse::<f64>()
            .map_err(|_| format!("line {line}: `{s}` is not a number"))
    };
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        if k == 0 {
            continue; // the title line
        }
        let l = raw.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        if l.starts_with("Atoms") {
            section = "atoms";
            continue;
        }
        if l.starts_with("Velocities") {
            section = "vel";
            continue;
        }
        if l.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) {
            section = "other";
            continue;
        }
        let f: Vec<&str> = l.split_whitespace().collect();
        match section {
            "" if f.len() >= 4 && f[2].ends_with("lo") => {
                let (a, b) = (num(f[0], line)?, num(f[1], line)?);
                match f[2] {
                    "xlo" => (lo.x, hi.x) = (a, b),
                    "ylo" => (lo.y, hi.y) = (a, b),
                    "zlo" => (lo.z, hi.z) = (a, b),
                    _ => {}
                }
            }
            "atoms" => {
                if f.len() < 7 {
                    return Err(format!(
                        "line {line}: expected `id type diameter density x y z`"
                    ));
                }
                atoms.push(DataAtom {
                    id: f[0]
                        .parse()
                        .map_err(|_| format!("line {line}: bad atom id `{}`", f[0]))?,
                    diameter: num(f[2], line)?,
                    density: num(f[3], line)?,
                    pos: Vec3::new(num(f[4], line)?, num(f[5], line)?, num(f[6], line)?),
                    vel: Vec3::ZERO,
                    omega: Vec3::ZERO,
                });
            }
            "vel" => {
                if index.len() != atoms.len() {
                    index = atoms.iter().enumerate().map(|(k, a)| (a.id, k)).collect();
                }
                if f.len() < 7 {
                    return Err(format!("line {line}: expected `id vx vy vz wx wy wz`"));
                }
                let id: u64 = f[0]
                    .parse()
                    .map_err(|_| format!("line {line}: bad atom id `{}`", f[0]))?;
                let k = *index
                    .get(&id)
                    .ok_or_else(|| format!("line {line}: velocity for unknown atom {id}"))?;
                let a = &mut atoms[k];
                a.vel = Vec3::new(num(f[1], line)?, num(f[2], line)?, num(f[3], line)?);
                a.omega = Vec3::new(num(f[4], line)?, num(f[5], line)?, num(f[6], line)?);
            }
            _ => {}
        }
    }
    if atoms.is_empty() {
        return Err("no `Atoms` section with atoms found".into());
    }
    if !(hi.x > lo.x && hi.y > lo.y && hi.z > lo.z) {
        return Err("the header has no `xlo xhi`, `ylo yhi`, `zlo zhi` box".into());
    }
    atoms.sort_by_key(|a| a.id);
    Ok(DataFile { atoms, lo, hi })
}

/// The file names, under `benches/data`, of the LAMMPS beds the speed
/// figures were measured on, by particle count. The library does not embed
/// them (3.2 MB): `remora bench` reads them (see `cli::sim::bench::bench_bed_text`),
/// and the tests and examples include them themselves.
pub const BEDS: [(usize, &str); 2] = [(556, "bed556.data"), (14000, "bed14000_L60.data")];
