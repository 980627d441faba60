//! Figures, each written as SVG and PNG (through temporary names, then renamed), with the numbers
//! behind them as CSV.
//!
//! Two kinds of figure cover the paper's: panels of curves ([`Panels`]: densities of states on
//! logarithmic axes, G against the control parameter with error bars) and drawings of networks
//! ([`Networks`]: edges coloured by tension). Text uses DejaVu Sans, embedded in the binary, so
//! PNGs render the same on a machine without fonts.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::ModelError;

/// One curve.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) in data units.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Dashed instead of solid.
    pub dashed: bool,
    /// Markers at the points.
    pub markers: bool,
    /// Vertical error bars: one half-width per point (empty: none).
    pub errors: Vec<f64>,
}

impl Series {
    /// A solid line.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            label: label.into(),
            points,
            color,
            dashed: false,
            markers: false,
            errors: Vec::new(),
        }
    }
}

/// One panel: axes, curves and marked x positions.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Title.
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// y axis label.
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Curves.
    pub series: Vec<Series>,
    /// Vertical lines (x, label), e.g. a critical point.
    pub vlines: Vec<(f64, String)>,
}

/// A row of panels.
#[derive(Debug, Clone)]
pub struct Panels(pub Vec<Panel>);

/// A segment of a network drawing, from `a` to `b`, with its tension.
#[derive(Debug, Clone, Copy)]
pub struct Segment {
    /// Start.
    pub a: [f64; 2],
    /// End (through the bond's periodic image).
    pub b: [f64; 2],
    /// Tension (positive: stretched).
    pub tension: f64,
}

/// A network in its periodic box.
#[derive(Debug, Clone)]
pub struct Network {
    /// Title.
    pub title: String,
    /// Box side lengths (unsheared).
    pub size: [f64; 2],
    /// Segments.
    pub segments: Vec<Segment>,
}

/// A row of network drawings.
#[derive(Debug, Clone)]
pub struct Networks(pub Vec<Network>);

/// Something that draws itself on any plotters backend.
pub trait Figure {
    /// Pixel size.
    fn size(&self) -> (u32, u32);
    /// Draw on `area`.
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

fn font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is part of the binary: a failure here is a build defect, not user input.
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../../assets/DejaVuSans.ttf"),
        )
        .unwrap_or_else(|_| panic!("the embedded DejaVu Sans font is invalid"));
    });
}

/// Write `stem.svg` and `stem.png`.
pub fn save(fig: &impl Figure, stem: &Path) -> Result<(), ModelError> {
    font();
    let io = |p: &Path, m: String| ModelError::Io { path: p.display().to_string(), message: m };
    let size = fig.size();
    let svg = stem.with_extension("svg");
    let tmp_svg = stem.with_extension("tmp.svg");
    {
        let root = SVGBackend::new(&tmp_svg, size).into_drawing_area();
        fig.draw(&root).map_err(|e| io(&svg, e))?;
        root.present().map_err(|e| io(&svg, e.to_string()))?;
    }
    std::fs::rename(&tmp_svg, &svg).map_err(|e| io(&svg, e.to_string()))?;
    let png = stem.with_extension("png");
    let tmp_png = stem.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp_png, size).into_drawing_area();
        fig.draw(&root).map_err(|e| io(&png, e))?;
        root.present().map_err(|e| io(&png, e.to_string()))?;
    }
    std::fs::rename(&tmp_png, &png).map_err(|e| io(&png, e.to_string()))
}

fn s<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

impl Figure for Panels {
    fn size(&self) -> (u32, u32) {
        (520 * self.0.len().max(1) as u32, 440)
    }
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        area.fill(&WHITE).map_err(s)?;
        let cells = area.split_evenly((1, self.0.len().max(1)));
        for (p, a) in self.0.iter().zip(&cells) {
            draw_panel(a, p)?;
        }
        Ok(())
    }
}

fn tr(v: f64, log: bool) -> Option<f64> {
    if log {
        (v > 0.0 && v.is_finite()).then(|| v.log10())
    } else {
        v.is_finite().then_some(v)
    }
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), String> {
    let pts: Vec<(f64, f64)> = p
        .series
        .iter()
        .flat_map(|s| {
            s.points.iter().filter_map(|&(x, y)| Some((tr(x, p.log_x)?, tr(y, p.log_y)?)))
        })
        .collect();
    let err_top: Vec<f64> = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().zip(&s.errors).filter_map(|(&(_, y), e)| tr(y + e, p.log_y)))
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in &pts {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    for &y in &err_top {
        y1 = y1.max(y);
    }
    for (x, _) in &p.vlines {
        if let Some(x) = tr(*x, p.log_x) {
            (x0, x1) = (x0.min(x), x1.max(x));
        }
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |a: f64, b: f64| if b > a { 0.04 * (b - a) } else { 0.5 };
    let (px, py) = (pad(x0, x1), pad(y0, y1));
    let (x0, x1, y0, y1) = (x0 - px, x1 + px, y0 - py, y1 + py);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 17))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(62)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(s)?;
    let fmt =
        |log: bool| move |v: &f64| if log { format!("1e{:.1}", v) } else { format!("{:.3}", v) };
    let (fx, fy) = (fmt(p.log_x), fmt(p.log_y));
    chart
        .configure_mesh()
        .x_desc(&p.x_label)
        .y_desc(&p.y_label)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style(("sans-serif", 12))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(s)?;
    for ser in &p.series {
        let data: Vec<(f64, f64)> = ser
            .points
            .iter()
            .filter_map(|&(x, y)| Some((tr(x, p.log_x)?, tr(y, p.log_y)?)))
            .collect();
        let style = ser.color.stroke_width(2);
        let color = ser.color;
        if ser.dashed {
            chart
                .draw_series(DashedLineSeries::new(data.clone(), 6, 4, style))
                .map_err(s)?
                .label(&ser.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        } else {
            chart
                .draw_series(LineSeries::new(data.clone(), style))
                .map_err(s)?
                .label(&ser.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        if ser.markers {
            chart
                .draw_series(data.iter().map(|&(x, y)| Circle::new((x, y), 3, color.filled())))
                .map_err(s)?;
        }
        if !ser.errors.is_empty() {
            let bars = ser.points.iter().zip(&ser.errors).filter_map(|(&(x, y), &e)| {
                let (xt, yt) = (tr(x, p.log_x)?, tr(y, p.log_y)?);
                let lo = tr(y - e, p.log_y).unwrap_or(y0);
                let hi = tr(y + e, p.log_y).unwrap_or(yt);
                Some(ErrorBar::new_vertical(xt, lo, yt, hi, color.stroke_width(1), 6))
            });
            chart.draw_series(bars).map_err(s)?;
        }
    }
    for (x, label) in &p.vlines {
        if let Some(x) = tr(*x, p.log_x) {
            let c = RGBColor(90, 90, 90);
            chart
                .draw_series(DashedLineSeries::new(vec![(x, y0), (x, y1)], 4, 4, c.stroke_width(1)))
                .map_err(s)?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(1))
                });
        }
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 12))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(s)?;
    Ok(())
}

/// Colour of a tension t on the scale tmax: red stretched, blue compressed, grey unstressed.
pub fn tension_color(t: f64, tmax: f64) -> RGBColor {
    let u = if tmax > 0.0 { (t / tmax).clamp(-1.0, 1.0) } else { 0.0 };
    let g = 200.0 * (1.0 - u.abs());
    if u >= 0.0 {
        RGBColor((200.0 + 55.0 * u) as u8, g as u8, g as u8)
    } else {
        RGBColor(g as u8, g as u8, (200.0 + 55.0 * -u) as u8)
    }
}

impl Figure for Networks {
    fn size(&self) -> (u32, u32) {
        (480 * self.0.len().max(1) as u32, 500)
    }
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        area.fill(&WHITE).map_err(s)?;
        let cells = area.split_evenly((1, self.0.len().max(1)));
        // One tension scale for all panels, so that an unstressed network shows grey.
        let tmax =
            self.0.iter().flat_map(|n| &n.segments).fold(0.0f64, |m, g| m.max(g.tension.abs()));
        for (net, a) in self.0.iter().zip(&cells) {
            let [lx, ly] = net.size;
            let mut chart = ChartBuilder::on(a)
                .caption(&net.title, ("sans-serif", 16))
                .margin(12)
                .build_cartesian_2d(0.0..lx, 0.0..ly)
                .map_err(s)?;
            // Each bond is drawn from its first end and, when it crosses the box, once more from
            // its second end's side, so that both pieces show inside the box.
            let wrap = |v: f64, l: f64| (v / l).floor() * l;
            let mut lines = Vec::new();
            for g in &net.segments {
                let c = tension_color(g.tension, tmax);
                let w =
                    if tmax > 0.0 { 1 + (2.0 * g.tension.abs() / tmax).round() as u32 } else { 1 };
                for base in [g.a, g.b] {
                    let (ox, oy) = (wrap(base[0], lx), wrap(base[1], ly));
                    lines.push(PathElement::new(
                        vec![(g.a[0] - ox, g.a[1] - oy), (g.b[0] - ox, g.b[1] - oy)],
                        c.stroke_width(w),
                    ));
                }
            }
            chart.draw_series(lines).map_err(s)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(0.0, 0.0), (lx, 0.0), (lx, ly), (0.0, ly), (0.0, 0.0)],
                    BLACK.stroke_width(1),
                )))
                .map_err(s)?;
        }
        Ok(())
    }
}

/// Write a CSV file atomically: a header line and rows.
pub fn write_csv(path: &Path, header: &[&str], rows: &[Vec<f64>]) -> Result<(), ModelError> {
    let mut text = header.join(",");
    text.push('\n');
    for r in rows {
        text += &r.iter().map(|v| format!("{v:e}")).collect::<Vec<_>>().join(",");
        text.push('\n');
    }
    crate::format::io::write_atomic(path, text.as_bytes())
}
