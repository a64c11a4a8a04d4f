//! Small, dependency-free SVG line plots: panels of series with nice ticks and optional bands.
//!
//! Enough for a person to look before they read: the track, the array depth and the tensions of
//! a run, with the limits drawn.

use std::fmt::Write;

/// One line on a panel.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// `(x, y)` points; non-finite ones break the line.
    pub points: Vec<(f64, f64)>,
    /// SVG colour.
    pub color: &'static str,
    /// Dashed line.
    pub dashed: bool,
}

/// A horizontal reference line (a limit or a band edge).
#[derive(Clone, Debug)]
pub struct Band {
    /// Its `y` value.
    pub value: f64,
    /// Label drawn at its right end.
    pub label: String,
    /// SVG colour.
    pub color: &'static str,
}

/// One plot panel.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Horizontal reference lines.
    pub bands: Vec<Band>,
    /// Draw y growing downwards (depth).
    pub y_down: bool,
    /// Same scale on both axes (a track).
    pub equal_aspect: bool,
    /// Scatter sets: each point a dot, no line.
    pub markers: Vec<Series>,
    /// Logarithmic x axis (non-positive values are left out).
    pub log_x: bool,
    /// Logarithmic y axis (non-positive values are left out).
    pub log_y: bool,
}

/// A "nice" tick step for a range: 1, 2 or 5 times a power of ten, about `n` ticks.
fn nice_step(span: f64, n: f64) -> f64 {
    let raw = (span / n).max(1e-300);
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    mag * if f < 1.5 {
        1.0
    } else if f < 3.5 {
        2.0
    } else if f < 7.5 {
        5.0
    } else {
        10.0
    }
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * (1.0 + lo.abs()) {
        let pad = 0.5 * (1.0 + lo.abs() * 0.05);
        return (lo - pad, hi + pad);
    }
    let pad = 0.04 * (hi - lo);
    (lo - pad, hi + pad)
}

fn fmt_tick(v: f64, step: f64) -> String {
    let v = if v.abs() < 1e-9 * step { 0.0 } else { v };
    if step >= 1.0 || v == 0.0 {
        format!("{v:.0}")
    } else {
        let digits = (-step.log10().floor()) as usize;
        format!("{v:.digits$}")
    }
}

/// Renders panels into one SVG document, `columns` panels per row.
pub fn svg(panels: &[Panel], columns: usize) -> String {
    let (pw, ph) = (520.0, 340.0);
    let cols = columns.max(1);
    let rows = panels.len().div_ceil(cols);
    let (w, h) = (pw * cols as f64, ph * rows as f64);
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(out, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    for (k, p) in panels.iter().enumerate() {
        let f = Frame::of(p, (k % cols) as f64 * pw, (k / cols) as f64 * ph, pw, ph);
        f.axes(&mut out, p);
        f.bands(&mut out, p);
        f.series(&mut out, p);
        f.markers(&mut out, p);
    }
    out.push_str("</svg>\n");
    out
}

/// One panel's place on the page and its axes' ranges (in log10 where an axis is log).
struct Frame {
    ox: f64,
    oy: f64,
    x0: f64,
    y0: f64,
    iw: f64,
    ih: f64,
    xl: f64,
    xh: f64,
    yl: f64,
    yh: f64,
    log_x: bool,
    log_y: bool,
    y_down: bool,
}

impl Frame {
    /// Panel `p` at `(ox, oy)` in a cell `pw` x `ph`.
    fn of(p: &Panel, ox: f64, oy: f64, pw: f64, ph: f64) -> Self {
        let (ml, mr, mt, mb) = (72.0, 24.0, 34.0, 48.0);
        let (x0, y0, iw, ih) = (ox + ml, oy + mt, pw - ml - mr, ph - mt - mb);
        // On a log axis everything is placed by its log10; a non-positive value is not finite there.
        let tx = |x: f64| if p.log_x { x.log10() } else { x };
        let ty = |y: f64| if p.log_y { y.log10() } else { y };
        let all = || p.series.iter().chain(&p.markers);
        let (mut xl, mut xh) = range(all().flat_map(|s| s.points.iter().map(|q| tx(q.0))));
        let (mut yl, mut yh) =
            range(all().flat_map(|s| s.points.iter().map(|q| ty(q.1))).chain(p.bands.iter().map(|b| ty(b.value))));
        if p.equal_aspect {
            // Widen the tighter axis so one metre is as long on both.
            let (sx, sy) = ((xh - xl) / iw, (yh - yl) / ih);
            if sx > sy {
                let c = 0.5 * (yl + yh);
                yl = c - 0.5 * sx * ih;
                yh = c + 0.5 * sx * ih;
            } else {
                let c = 0.5 * (xl + xh);
                xl = c - 0.5 * sy * iw;
                xh = c + 0.5 * sy * iw;
            }
        }
        Self { ox, oy, x0, y0, iw, ih, xl, xh, yl, yh, log_x: p.log_x, log_y: p.log_y, y_down: p.y_down }
    }

    fn tx(&self, x: f64) -> f64 {
        if self.log_x {
            x.log10()
        } else {
            x
        }
    }

    fn ty(&self, y: f64) -> f64 {
        if self.log_y {
            y.log10()
        } else {
            y
        }
    }

    fn px(&self, x: f64) -> f64 {
        self.x0 + (x - self.xl) / (self.xh - self.xl) * self.iw
    }

    fn py(&self, y: f64) -> f64 {
        let Self { y0, ih, yl, yh, .. } = *self;
        if self.y_down {
            y0 + (y - yl) / (yh - yl) * ih
        } else {
            y0 + ih - (y - yl) / (yh - yl) * ih
        }
    }

    /// The title, the frame, the ticks with their grid lines, and the axis labels.
    fn axes(&self, out: &mut String, p: &Panel) {
        let Self { ox, oy, x0, y0, iw, ih, xl, xh, yl, yh, .. } = *self;
        let tick_label = |t: f64, step: f64, log: bool| if log { fmt_power(t) } else { fmt_tick(t, step) };
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="14" font-weight="bold">{}</text>"#,
            x0,
            oy + 20.0,
            esc(&p.title)
        );
        let _ = writeln!(out, r##"<rect x="{x0}" y="{y0}" width="{iw}" height="{ih}" fill="none" stroke="#444"/>"##);
        let sx = if p.log_x { 1.0f64.max(nice_step(xh - xl, 6.0).round()) } else { nice_step(xh - xl, 6.0) };
        let mut t = (xl / sx).ceil() * sx;
        while t <= xh {
            let x = self.px(t);
            let _ = writeln!(
                out,
                r##"<line x1="{x:.1}" y1="{y0}" x2="{x:.1}" y2="{}" stroke="#ddd"/><text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"##,
                y0 + ih,
                y0 + ih + 16.0,
                tick_label(t, sx, p.log_x)
            );
            t += sx;
        }
        let sy = if p.log_y { 1.0f64.max(nice_step(yh - yl, 5.0).round()) } else { nice_step(yh - yl, 5.0) };
        let mut t = (yl / sy).ceil() * sy;
        while t <= yh {
            let y = self.py(t);
            let _ = writeln!(
                out,
                r##"<line x1="{x0}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
                x0 + iw,
                x0 - 6.0,
                y + 4.0,
                tick_label(t, sy, p.log_y)
            );
            t += sy;
        }
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            x0 + iw / 2.0,
            y0 + ih + 36.0,
            esc(&p.x_label)
        );
        let _ = writeln!(
            out,
            r#"<text transform="translate({},{}) rotate(-90)" text-anchor="middle">{}</text>"#,
            ox + 16.0,
            y0 + ih / 2.0,
            esc(&p.y_label)
        );
    }

    /// The bands: dashed lines across, labelled at the right.
    fn bands(&self, out: &mut String, p: &Panel) {
        let Self { x0, iw, .. } = *self;
        for b in &p.bands {
            let y = self.py(self.ty(b.value));
            let _ = writeln!(
                out,
                r#"<line x1="{x0}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="{}" stroke-width="1.5" stroke-dasharray="6 4"/><text x="{}" y="{:.1}" text-anchor="end" fill="{}">{}</text>"#,
                x0 + iw,
                b.color,
                x0 + iw - 4.0,
                y - 4.0,
                b.color,
                esc(&b.label)
            );
        }
    }

    /// The lines, each broken where a value is not finite, and their legend.
    fn series(&self, out: &mut String, p: &Panel) {
        let Self { x0, y0, .. } = *self;
        for (i, s) in p.series.iter().enumerate() {
            let mut d = String::new();
            let mut pen = false;
            for &(x, y) in &s.points {
                let (x, y) = (self.tx(x), self.ty(y));
                if x.is_finite() && y.is_finite() {
                    let _ = write!(d, "{}{:.1},{:.1} ", if pen { "L" } else { "M" }, self.px(x), self.py(y));
                    pen = true;
                } else {
                    pen = false;
                }
            }
            let dash = if s.dashed { r#" stroke-dasharray="5 3""# } else { "" };
            let _ = writeln!(
                out,
                r#"<path d="{}" fill="none" stroke="{}" stroke-width="1.6"{dash}/>"#,
                d.trim_end(),
                s.color
            );
            // A series without a label (the second line of a pair) has no legend entry.
            if s.label.is_empty() {
                continue;
            }
            let ly = y0 + 14.0 + 15.0 * i as f64;
            let _ = writeln!(
                out,
                r#"<line x1="{}" y1="{ly}" x2="{}" y2="{ly}" stroke="{}" stroke-width="2"{dash}/><text x="{}" y="{}">{}</text>"#,
                x0 + 8.0,
                x0 + 28.0,
                s.color,
                x0 + 32.0,
                ly + 4.0,
                esc(&s.label)
            );
        }
    }

    /// The point markers and their legend, below the lines'.
    fn markers(&self, out: &mut String, p: &Panel) {
        let Self { x0, y0, .. } = *self;
        for (i, s) in p.markers.iter().enumerate() {
            for &(x, y) in &s.points {
                let (x, y) = (self.tx(x), self.ty(y));
                if x.is_finite() && y.is_finite() {
                    let _ = writeln!(
                        out,
                        r#"<circle cx="{:.1}" cy="{:.1}" r="3.5" fill="{}"/>"#,
                        self.px(x),
                        self.py(y),
                        s.color
                    );
                }
            }
            let ly = y0 + 14.0 + 15.0 * (p.series.len() + i) as f64;
            let _ = writeln!(
                out,
                r#"<circle cx="{}" cy="{ly}" r="3.5" fill="{}"/><text x="{}" y="{}">{}</text>"#,
                x0 + 18.0,
                s.color,
                x0 + 32.0,
                ly + 4.0,
                esc(&s.label)
            );
        }
    }
}

/// A tick label on a log axis: the value `10^t`.
fn fmt_power(t: f64) -> String {
    let v = 10f64.powf(t.round());
    if (1e-3..1e5).contains(&v) {
        let digits = if v < 1.0 { (-v.log10()).round() as usize } else { 0 };
        format!("{v:.digits$}")
    } else {
        format!("1e{}", t.round())
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(10.0, 5.0), 2.0);
        assert_eq!(nice_step(900.0, 6.0), 200.0);
        assert!((nice_step(0.07, 5.0) - 0.01).abs() < 1e-15);
    }

    #[test]
    fn renders_series_bands_and_skips_non_finite_points() {
        let p = Panel {
            title: "depth".into(),
            x_label: "t".into(),
            y_label: "m".into(),
            series: vec![Series {
                label: "tail <a>".into(),
                points: vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0), (3.0, 2.0)],
                color: "blue",
                dashed: false,
            }],
            bands: vec![Band { value: 2.5, label: "limit".into(), color: "red" }],
            y_down: true,
            ..Default::default()
        };
        let s = svg(&[p.clone(), p], 2);
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert_eq!(s.matches("<path").count(), 2);
        assert!(s.contains("tail &lt;a&gt;") && s.contains("limit"));
        // The NaN breaks the line into two sub-paths.
        let d = s.split("<path d=\"").nth(1).unwrap();
        assert_eq!(d.split('"').next().unwrap().matches('M').count(), 2);
    }

    #[test]
    fn log_axes_place_markers_by_decade() {
        let p = Panel {
            markers: vec![Series {
                label: "runs".into(),
                points: vec![(0.01, 1.0), (1.0, 0.001), (-1.0, 5.0)],
                color: "blue",
                dashed: false,
            }],
            log_x: true,
            log_y: true,
            ..Default::default()
        };
        let s = svg(&[p], 1);
        // Two dots (the non-positive x is left out) and the legend's dot.
        assert_eq!(s.matches("<circle").count(), 3, "{s}");
        assert!(s.contains(">0.01<") && s.contains(">0.001<"), "decade labels: {s}");
        assert_eq!(fmt_power(2.0), "100");
        assert_eq!(fmt_power(-7.0), "1e-7");
    }
}
