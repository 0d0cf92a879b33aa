//! Model terms (`A`, `AB`, `A^2`, …) and model families (mean, linear, 2FI,
//! quadratic, cubic, or a user-chosen hierarchical set).

use crate::doe::error::DoeError;
use crate::doe::factor::{letter, LETTERS};
use serde::{Deserialize, Serialize};

/// A monomial in the coded factors: `powers[i]` is the exponent of factor i.
/// All zeros is the intercept.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Term {
    pub powers: Vec<u32>,
}

impl Term {
    pub fn intercept(k: usize) -> Term {
        Term { powers: vec![0; k] }
    }

    /// Total degree (0 for the intercept).
    pub fn order(&self) -> u32 {
        self.powers.iter().sum()
    }

    pub fn is_intercept(&self) -> bool {
        self.order() == 0
    }

    /// Design-Expert's name: `Intercept`, `A`, `AB`, `A^2`, `A^2B`, `ABC`.
    pub fn name(&self) -> String {
        if self.is_intercept() {
            return "Intercept".into();
        }
        let mut s = String::new();
        for (i, &e) in self.powers.iter().enumerate() {
            if e >= 1 {
                s.push(letter(i));
            }
            if e >= 2 {
                s.push('^');
                s.push_str(&e.to_string());
            }
        }
        s
    }

    /// Parses a name like `AB`, `A^2`, `A2`, `A*B`, `Intercept` for `k` factors.
    pub fn parse(name: &str, k: usize) -> Result<Term, DoeError> {
        let t = name.trim();
        if t.eq_ignore_ascii_case("intercept") || t == "1" {
            return Ok(Term::intercept(k));
        }
        let mut powers = vec![0u32; k];
        let chars: Vec<char> = t
            .chars()
            .filter(|c| !c.is_whitespace() && *c != '*')
            .collect();
        let mut i = 0;
        if chars.is_empty() {
            return Err(DoeError::InvalidModel(format!("empty term name '{name}'")));
        }
        while i < chars.len() {
            let c = chars[i].to_ascii_uppercase();
            let idx = LETTERS.find(c).filter(|&j| j < k).ok_or_else(|| {
                DoeError::InvalidModel(format!(
                    "term '{name}': '{}' is not one of the {k} factor letters",
                    chars[i]
                ))
            })?;
            i += 1;
            if i < chars.len() && chars[i] == '^' {
                i += 1;
            }
            let start = i;
            while i < chars.len() && chars[i].is_ascii_digit() {
                i += 1;
            }
            let e: u32 = if start == i {
                1
            } else {
                chars[start..i]
                    .iter()
                    .collect::<String>()
                    .parse()
                    .unwrap_or(1)
            };
            powers[idx] += e;
        }
        Ok(Term { powers })
    }

    /// The value of the monomial at coded point `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.powers
            .iter()
            .zip(x)
            .map(|(&e, &v)| v.powi(e as i32))
            .product()
    }

    /// Whether `self` divides `other` (is contained in it) and differs from it.
    pub fn contained_in(&self, other: &Term) -> bool {
        self != other && self.powers.iter().zip(&other.powers).all(|(a, b)| a <= b)
    }

    /// The terms one degree lower that hierarchy requires (dividing by one factor).
    pub fn parents(&self) -> Vec<Term> {
        let mut v = Vec::new();
        for i in 0..self.powers.len() {
            if self.powers[i] > 0 {
                let mut p = self.clone();
                p.powers[i] -= 1;
                if !p.is_intercept() && !v.contains(&p) {
                    v.push(p);
                }
            }
        }
        v
    }
}

/// A model family, or an explicit list of term names.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelSpec {
    Mean,
    Linear,
    #[serde(rename = "2fi")]
    TwoFi,
    Quadratic,
    /// Full cubic (usually aliased in response-surface designs).
    Cubic,
    /// User-chosen term names (must be hierarchical); the intercept is always included.
    Terms(Vec<String>),
}

impl ModelSpec {
    /// Parses `mean`, `linear`, `2fi`, `quadratic`, `cubic`.
    pub fn parse(s: &str) -> Result<ModelSpec, DoeError> {
        Ok(match s.trim().to_ascii_lowercase().as_str() {
            "mean" => ModelSpec::Mean,
            "linear" => ModelSpec::Linear,
            "2fi" | "twofi" | "interaction" => ModelSpec::TwoFi,
            "quadratic" => ModelSpec::Quadratic,
            "cubic" => ModelSpec::Cubic,
            other => {
                return Err(DoeError::InvalidModel(format!(
                    "unknown model '{other}' (mean, linear, 2fi, quadratic, cubic)"
                )))
            }
        })
    }

    /// The model terms, intercept first, in Design-Expert's order.
    pub fn terms(&self, k: usize) -> Result<Vec<Term>, DoeError> {
        let upto = match self {
            ModelSpec::Mean => 0,
            ModelSpec::Linear => 1,
            ModelSpec::TwoFi => 2,
            ModelSpec::Quadratic => 3,
            ModelSpec::Cubic => 4,
            ModelSpec::Terms(names) => {
                let mut v = vec![Term::intercept(k)];
                for n in names {
                    let t = Term::parse(n, k)?;
                    if !v.contains(&t) {
                        v.push(t);
                    }
                }
                let mut v = sort_terms(v);
                v.dedup();
                check_hierarchy(&v)?;
                return Ok(v);
            }
        };
        let mut v = vec![Term::intercept(k)];
        if upto >= 1 {
            v.extend(linear_terms(k));
        }
        if upto >= 2 {
            v.extend(interaction_terms(k));
        }
        if upto >= 3 {
            v.extend(square_terms(k));
        }
        if upto >= 4 {
            v.extend(cubic_terms(k));
        }
        Ok(v)
    }
}

fn unit(k: usize, i: usize, e: u32) -> Term {
    let mut p = vec![0; k];
    p[i] = e;
    Term { powers: p }
}

pub(crate) fn linear_terms(k: usize) -> Vec<Term> {
    (0..k).map(|i| unit(k, i, 1)).collect()
}

pub(crate) fn interaction_terms(k: usize) -> Vec<Term> {
    let mut v = Vec::new();
    for i in 0..k {
        for j in i + 1..k {
            let mut p = vec![0; k];
            p[i] = 1;
            p[j] = 1;
            v.push(Term { powers: p });
        }
    }
    v
}

pub(crate) fn square_terms(k: usize) -> Vec<Term> {
    (0..k).map(|i| unit(k, i, 2)).collect()
}

/// Third-order terms: ABC-type, then A^2B-type, then A^3.
pub(crate) fn cubic_terms(k: usize) -> Vec<Term> {
    let mut v = Vec::new();
    for i in 0..k {
        for j in i + 1..k {
            for l in j + 1..k {
                let mut p = vec![0; k];
                p[i] = 1;
                p[j] = 1;
                p[l] = 1;
                v.push(Term { powers: p });
            }
        }
    }
    for i in 0..k {
        for j in 0..k {
            if i != j {
                let mut p = vec![0; k];
                p[i] = 2;
                p[j] = 1;
                v.push(Term { powers: p });
            }
        }
    }
    for i in 0..k {
        v.push(unit(k, i, 3));
    }
    v
}

/// Sorts terms as Design-Expert lists them: by order, linear by letter, then
/// interactions before pure powers within the second order.
pub fn sort_terms(mut v: Vec<Term>) -> Vec<Term> {
    v.sort_by(|a, b| {
        let ka = (a.order(), a.powers.iter().max().cloned().unwrap_or(0));
        let kb = (b.order(), b.powers.iter().max().cloned().unwrap_or(0));
        ka.cmp(&kb).then_with(|| b.powers.cmp(&a.powers))
    });
    v
}

/// Errors when some term lacks a lower-order term it contains.
pub fn check_hierarchy(terms: &[Term]) -> Result<(), DoeError> {
    for t in terms {
        for p in t.parents() {
            if !terms.contains(&p) {
                return Err(DoeError::NotHierarchical {
                    term: t.name(),
                    missing: p.name(),
                });
            }
        }
    }
    Ok(())
}
