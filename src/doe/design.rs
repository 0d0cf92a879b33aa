//! Experimental designs: Box–Behnken (3–7 factors), central composite
//! (circumscribed, face-centred, inscribed) and the 3^k factorial, in standard
//! order, with optional blocks and a seeded randomised run order.

use crate::doe::error::DoeError;
use crate::doe::factor::Factor;
use crate::rng::Rng;
use serde::{Deserialize, Serialize};

/// Which family a design belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DesignKind {
    BoxBehnken,
    /// Central composite; `alpha` is the axial distance in coded units of the
    /// factorial cube (inscribed designs are rescaled so that every level lies in −1…+1).
    CentralComposite {
        variant: CcdVariant,
        alpha: f64,
    },
    ThreeLevelFactorial,
}

/// Central-composite variants.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CcdVariant {
    /// Factorial points at ±1, axial at ±α with α = (2^k)^{1/4} (rotatable).
    Circumscribed,
    /// α = 1: axial points on the faces of the cube.
    FaceCentred,
    /// The rotatable design scaled so that the axial points sit at ±1.
    Inscribed,
}

/// One run of a design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Run {
    /// Position in standard order, from 1.
    pub std_order: usize,
    /// Position in run order, from 1 (equals `std_order` unless randomised).
    pub run_order: usize,
    /// Block number, from 1 (all 1 when unblocked).
    pub block: usize,
    /// Levels in coded units (−1…+1 on the factorial cube).
    pub coded: Vec<f64>,
    /// Levels in actual units.
    pub actual: Vec<f64>,
    /// Whether this is a centre point.
    pub center: bool,
}

/// A design: factors and runs (kept in standard order; `run_order` says the order to run).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Design {
    pub kind: DesignKind,
    pub factors: Vec<Factor>,
    pub runs: Vec<Run>,
    /// Number of blocks (1 when unblocked).
    pub blocks: usize,
    /// Seed of the randomisation, when randomised.
    pub seed: Option<u64>,
}

impl Design {
    /// The runs sorted by run order.
    pub fn runs_in_run_order(&self) -> Vec<&Run> {
        let mut v: Vec<&Run> = self.runs.iter().collect();
        v.sort_by_key(|r| r.run_order);
        v
    }

    /// Randomises the run order (within blocks) with a seeded generator;
    /// the same seed always gives the same order.
    pub fn randomize(&mut self, seed: u64) {
        let mut rng = Rng::from_state(seed);
        let mut next = 1;
        for b in 1..=self.blocks {
            let mut idx: Vec<usize> = (0..self.runs.len())
                .filter(|&i| self.runs[i].block == b)
                .collect();
            for i in (1..idx.len()).rev() {
                let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                idx.swap(i, j);
            }
            for i in idx {
                self.runs[i].run_order = next;
                next += 1;
            }
        }
        self.seed = Some(seed);
    }

    /// Coded levels of all runs in standard order.
    pub fn coded_matrix(&self) -> Vec<Vec<f64>> {
        self.runs.iter().map(|r| r.coded.clone()).collect()
    }
}

/// The 2^m factorial in standard order (first factor changes fastest): (−,−), (+,−), (−,+), (+,+).
fn two_level(m: usize) -> Vec<Vec<f64>> {
    (0..1usize << m)
        .map(|i| {
            (0..m)
                .map(|j| if (i >> j) & 1 == 1 { 1.0 } else { -1.0 })
                .collect()
        })
        .collect()
}

/// Box–Behnken generator rows: each a set of factor indices varied together at ±1
/// (others at 0), with the block each belongs to in the published blocked design.
/// 3 factors: pairs AB, AC, BC (Design-Expert's order). 4 and 5 factors: the pairs
/// in Box & Behnken's (1960) orthogonal blocks (4 factors in the order Stat-Ease's
/// dexpy uses, 5 factors in R rsm's order). 6 and 7 factors: the published
/// three-factor generator sets, each factor in three (6) or three of seven (7) sets
/// and every pair together at least once (R rsm 2.10 lists {1,5,6} for the fifth
/// 6-factor set, which never varies factors 2 and 6 together, so BF would not be
/// estimable; {2,5,6} is the balanced set). Their two blocks are the half-fractions of
/// each 2^3 (sign of the product of the varied levels), orthogonal to the full quadratic.
/// Generator sets (factor indices varied together) with their block (0: by half-fraction).
type Generators = Vec<(Vec<usize>, usize)>;

fn bbd_generators(k: usize) -> Result<(Generators, usize), DoeError> {
    let g = |v: &[(&[usize], usize)]| -> Generators {
        v.iter().map(|(s, b)| (s.to_vec(), *b)).collect()
    };
    Ok(match k {
        3 => (g(&[(&[0, 1], 1), (&[0, 2], 1), (&[1, 2], 1)]), 1),
        4 => (
            g(&[
                (&[0, 1], 1),
                (&[2, 3], 1),
                (&[0, 3], 2),
                (&[1, 2], 2),
                (&[0, 2], 3),
                (&[1, 3], 3),
            ]),
            3,
        ),
        5 => (
            g(&[
                (&[0, 1], 1),
                (&[0, 2], 1),
                (&[2, 3], 1),
                (&[3, 4], 1),
                (&[1, 4], 1),
                (&[0, 3], 2),
                (&[0, 4], 2),
                (&[1, 2], 2),
                (&[1, 3], 2),
                (&[2, 4], 2),
            ]),
            2,
        ),
        6 => (
            g(&[
                (&[0, 1, 3], 0),
                (&[1, 2, 4], 0),
                (&[2, 3, 5], 0),
                (&[0, 3, 4], 0),
                (&[1, 4, 5], 0),
                (&[0, 2, 5], 0),
            ]),
            2,
        ),
        7 => (
            g(&[
                (&[3, 4, 5], 0),
                (&[0, 5, 6], 0),
                (&[1, 4, 6], 0),
                (&[0, 1, 3], 0),
                (&[2, 3, 6], 0),
                (&[0, 2, 4], 0),
                (&[1, 2, 5], 0),
            ]),
            2,
        ),
        _ => {
            return Err(DoeError::InvalidDesign(format!(
                "Box–Behnken designs are defined here for 3 to 7 factors, got {k}"
            )))
        }
    })
}

fn check_factors(factors: &[Factor]) -> Result<(), DoeError> {
    for f in factors {
        f.validate()?;
    }
    for (i, f) in factors.iter().enumerate() {
        if factors[..i].iter().any(|g| g.name == f.name) {
            return Err(DoeError::InvalidFactor {
                name: f.name.clone(),
                reason: "given twice".into(),
            });
        }
    }
    Ok(())
}

fn build(
    kind: DesignKind,
    factors: &[Factor],
    points: Vec<(Vec<f64>, usize)>,
    blocks: usize,
    center: usize,
) -> Design {
    let mut runs = Vec::new();
    let k = factors.len();
    let push = |coded: Vec<f64>, block: usize, runs: &mut Vec<Run>| {
        let actual = coded
            .iter()
            .zip(factors)
            .map(|(&c, f)| f.to_actual(c))
            .collect();
        let center = coded.iter().all(|&c| c == 0.0);
        let n = runs.len() + 1;
        runs.push(Run {
            std_order: n,
            run_order: n,
            block,
            coded,
            actual,
            center,
        });
    };
    if blocks <= 1 {
        for (c, _) in points {
            push(c, 1, &mut runs);
        }
        for _ in 0..center {
            push(vec![0.0; k], 1, &mut runs);
        }
    } else {
        // Centre points are spread over the blocks as evenly as possible.
        for b in 1..=blocks {
            for (c, _) in points.iter().filter(|(_, pb)| *pb == b) {
                push(c.clone(), b, &mut runs);
            }
            let nc = center / blocks + usize::from(b <= center % blocks);
            for _ in 0..nc {
                push(vec![0.0; k], b, &mut runs);
            }
        }
    }
    Design {
        kind,
        factors: factors.to_vec(),
        runs,
        blocks: blocks.max(1),
        seed: None,
    }
}

/// A Box–Behnken design for 3–7 factors with `center` centre points, in standard
/// order. With `blocked`, the published orthogonal blocks are used (4–7 factors)
/// and the centre points are shared out over the blocks.
pub fn box_behnken(factors: &[Factor], center: usize, blocked: bool) -> Result<Design, DoeError> {
    check_factors(factors)?;
    let k = factors.len();
    let (gens, nblocks) = bbd_generators(k)?;
    if blocked && nblocks < 2 {
        return Err(DoeError::InvalidDesign(format!(
            "the {k}-factor Box–Behnken design has no orthogonal blocking"
        )));
    }
    let mut points = Vec::new();
    for (set, block) in &gens {
        for f in two_level(set.len()) {
            let mut x = vec![0.0; k];
            for (j, &i) in set.iter().enumerate() {
                x[i] = f[j];
            }
            let b = if *block > 0 {
                *block
            } else {
                // Half-fraction blocking: product of the varied levels.
                if f.iter().product::<f64>() < 0.0 {
                    1
                } else {
                    2
                }
            };
            points.push((x, b));
        }
    }
    Ok(build(
        DesignKind::BoxBehnken,
        factors,
        points,
        if blocked { nblocks } else { 1 },
        center,
    ))
}

/// A central composite design: the full 2^k factorial, 2k axial points and
/// `center` centre points. `alpha` overrides the axial distance (circumscribed
/// only); by default it is rotatable, α = (2^k)^{1/4}. With `blocked`, the factorial
/// part is block 1 and the axial part block 2 (centre points shared out).
pub fn central_composite(
    factors: &[Factor],
    variant: CcdVariant,
    alpha: Option<f64>,
    center: usize,
    blocked: bool,
) -> Result<Design, DoeError> {
    check_factors(factors)?;
    let k = factors.len();
    if !(2..=10).contains(&k) {
        return Err(DoeError::InvalidDesign(format!(
            "central composite designs need 2 to 10 factors, got {k}"
        )));
    }
    let rot = ((1usize << k) as f64).powf(0.25);
    let a = match variant {
        CcdVariant::Circumscribed => alpha.unwrap_or(rot),
        CcdVariant::FaceCentred => 1.0,
        CcdVariant::Inscribed => alpha.unwrap_or(rot),
    };
    if !(a.is_finite() && a > 0.0) {
        return Err(DoeError::InvalidDesign(format!(
            "alpha must be positive, got {a}"
        )));
    }
    let (fact, axial) = match variant {
        CcdVariant::Inscribed => (1.0 / a, 1.0),
        _ => (1.0, a),
    };
    let mut points = Vec::new();
    for f in two_level(k) {
        points.push((f.iter().map(|v| v * fact).collect(), 1));
    }
    for i in 0..k {
        for s in [-1.0, 1.0] {
            let mut x = vec![0.0; k];
            x[i] = s * axial;
            points.push((x, 2));
        }
    }
    Ok(build(
        DesignKind::CentralComposite { variant, alpha: a },
        factors,
        points,
        if blocked { 2 } else { 1 },
        center,
    ))
}

/// The 3^k full factorial (levels −1, 0, +1; first factor changes fastest), plus
/// `center` extra centre points.
pub fn three_level_factorial(factors: &[Factor], center: usize) -> Result<Design, DoeError> {
    check_factors(factors)?;
    let k = factors.len();
    if !(1..=8).contains(&k) {
        return Err(DoeError::InvalidDesign(format!(
            "3^k factorials are built here for 1 to 8 factors, got {k}"
        )));
    }
    let n = 3usize.pow(k as u32);
    let points = (0..n)
        .map(|mut i| {
            let x = (0..k)
                .map(|_| {
                    let l = (i % 3) as f64 - 1.0;
                    i /= 3;
                    l
                })
                .collect();
            (x, 1)
        })
        .collect();
    Ok(build(
        DesignKind::ThreeLevelFactorial,
        factors,
        points,
        1,
        center,
    ))
}
