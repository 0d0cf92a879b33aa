//! SVG plotting shared by the reports: a frame with its axes, a line, the
//! document around them. Pure: strings out.

use std::fmt::Write;

pub(crate) const W: f64 = 560.0;
pub(crate) const H: f64 = 300.0;
pub(crate) const PAD: f64 = 50.0;

pub(crate) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

pub(crate) fn g(v: f64) -> String {
    if v == 0.0 || (1e-3..1e4).contains(&v.abs()) {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

pub(crate) struct Frame {
    pub(crate) x0: f64,
    pub(crate) x1: f64,
    pub(crate) y0: f64,
    pub(crate) y1: f64,
}

impl Frame {
    pub(crate) fn new(xs: &[f64], ys: &[f64]) -> Frame {
        let span = |v: &[f64]| {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if !(lo.is_finite() && hi.is_finite()) {
                (0.0, 1.0)
            } else if hi > lo {
                (lo, hi)
            } else {
                (
                    lo - 0.5 * lo.abs().max(1e-12),
                    hi + 0.5 * hi.abs().max(1e-12),
                )
            }
        };
        let (x0, x1) = span(xs);
        let (y0, y1) = span(ys);
        let m = 0.05 * (y1 - y0);
        Frame {
            x0,
            x1,
            y0: y0 - m,
            y1: y1 + m,
        }
    }
    pub(crate) fn px(&self, x: f64) -> f64 {
        PAD + (x - self.x0) / (self.x1 - self.x0) * (W - 1.5 * PAD)
    }
    pub(crate) fn py(&self, y: f64) -> f64 {
        H - PAD + (self.y0 - y) / (self.y1 - self.y0) * (H - 1.5 * PAD)
    }
    pub(crate) fn axes(&self, out: &mut String, xl: &str, yl: &str) {
        let _ = write!(
            out,
            r##"<rect x="{PAD}" y="{}" width="{}" height="{}" fill="none" stroke="#444"/>"##,
            PAD * 0.5,
            W - 1.5 * PAD,
            H - 1.5 * PAD
        );
        for (v, anchor, x, y) in [
            (self.x0, "start", PAD, H - PAD + 16.0),
            (self.x1, "end", W - PAD * 0.5, H - PAD + 16.0),
        ] {
            let _ = write!(
                out,
                r#"<text x="{x}" y="{y}" font-size="11" text-anchor="{anchor}">{}</text>"#,
                g(v)
            );
        }
        for (v, y) in [(self.y0, H - PAD), (self.y1, PAD * 0.5 + 10.0)] {
            let _ = write!(
                out,
                r#"<text x="{}" y="{y}" font-size="11" text-anchor="end">{}</text>"#,
                PAD - 4.0,
                g(v)
            );
        }
        let _ = write!(
            out,
            r#"<text x="{}" y="{}" font-size="12" text-anchor="middle">{}</text><text x="12" y="{}" font-size="12" transform="rotate(-90 12 {})" text-anchor="middle">{}</text>"#,
            W / 2.0,
            H - 12.0,
            esc(xl),
            H / 2.0,
            H / 2.0,
            esc(yl)
        );
    }
}

pub(crate) fn svg(body: &str, title: &str) -> String {
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}"><title>{}</title><rect width="100%" height="100%" fill="white"/>{body}</svg>
"#,
        esc(title)
    )
}

pub(crate) fn polyline(f: &Frame, xs: &[f64], ys: &[f64], style: &str) -> String {
    let pts: Vec<String> = xs
        .iter()
        .zip(ys)
        .map(|(x, y)| format!("{:.1},{:.1}", f.px(*x), f.py(*y)))
        .collect();
    format!(
        r#"<polyline fill="none" {style} points="{}"/>"#,
        pts.join(" ")
    )
}
