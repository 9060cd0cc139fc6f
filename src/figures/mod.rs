//! Figures as PNG and SVG (plotters): line plots with several series, panels, 3D
//! paths and point clouds, and HdrHistogram percentile plots.
//!
//! Every figure is described as data ([`Figure`]) and rendered twice by [`save`]:
//! `<name>.png` (bitmap backend) and `<name>.svg`. Text uses the DejaVu Sans font from
//! the system (Debian package `fonts-dejavu-core`), loaded once at run time; set
//! `RTBOT_FONT` to another TrueType file to override. [`run_figures`] draws the figures
//! of a real-time run folder from the monitor's `samples.csv`.

mod run;

pub use run::{Args, run, run_figures};

use anyhow::{Context, Result, anyhow};
use hdrhistogram::Histogram;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The font family every figure uses.
const FONT: &str = "sans-serif";

/// Where the DejaVu Sans font is looked for (after `RTBOT_FONT`).
const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/freefont/FreeSans.ttf",
];

/// Load and register the font once (needed for any text in a figure).
pub fn init_fonts() -> Result<()> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let mut candidates: Vec<PathBuf> = Vec::new();
        if let Some(p) = std::env::var_os("RTBOT_FONT") {
            candidates.push(PathBuf::from(p));
        }
        candidates.extend(FONT_PATHS.iter().map(PathBuf::from));
        for path in &candidates {
            let Ok(bytes) = std::fs::read(path) else { continue };
            // plotters keeps fonts for the whole process: leak one copy, once.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            if plotters::style::register_font(FONT, FontStyle::Normal, bytes).is_ok() {
                let _ = plotters::style::register_font(FONT, FontStyle::Bold, bytes);
                return Ok(());
            }
        }
        Err(format!(
            "no usable TrueType font for the figures (looked for {}); install the Debian package fonts-dejavu-core \
             or set RTBOT_FONT to a .ttf file",
            FONT_PATHS.join(", ")
        ))
    })
    .clone()
    .map_err(|e| anyhow!(e))
}

/// Ten distinguishable colours (matplotlib's tab10).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The `i`-th palette colour (wrapping).
pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Style {
    /// Solid line of the given width (px).
    Line(u32),
    /// Dashed line of the given width (px).
    Dashed(u32),
    /// Filled circles of the given radius (px).
    Dots(u32),
    /// Crosses of the given half-size (px), e.g. to mark clamped samples.
    Crosses(u32),
}

/// One series of a 2D plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend entry; empty for none.
    pub name: String,
    /// Points `(x, y)` in the plot's units.
    pub points: Vec<(f64, f64)>,
    /// Drawing style.
    pub style: Style,
    /// Colour; `None` picks the palette colour of the series' index.
    pub color: Option<RGBColor>,
}

impl Series {
    /// A solid line, 2 px.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series { name: name.into(), points, style: Style::Line(2), color: None }
    }
    /// A dashed line, 2 px.
    pub fn dashed(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series { name: name.into(), points, style: Style::Dashed(2), color: None }
    }
    /// Filled dots, radius 2 px.
    pub fn dots(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series { name: name.into(), points, style: Style::Dots(2), color: None }
    }
    /// Crosses, half-size 4 px.
    pub fn crosses(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series { name: name.into(), points, style: Style::Crosses(4), color: None }
    }
    /// With a fixed colour.
    pub fn with_color(mut self, c: RGBColor) -> Self {
        self.color = Some(c);
        self
    }
    /// With another style.
    pub fn with_style(mut self, s: Style) -> Self {
        self.style = s;
        self
    }
}

/// A horizontal or vertical reference line (dashed, with a legend entry).
#[derive(Clone, Debug, PartialEq)]
pub struct RefLine {
    /// Position on its axis (plot units).
    pub value: f64,
    /// Legend entry.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
}

/// Filled polygons (e.g. a workspace region).
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// Legend entry.
    pub name: String,
    /// Polygons `(x, y)`.
    pub polygons: Vec<Vec<(f64, f64)>>,
    /// Fill colour.
    pub color: RGBColor,
}

/// A 2D chart.
#[derive(Clone, Debug, Default)]
pub struct LinePlot {
    /// Caption.
    pub title: String,
    /// x axis label, with units.
    pub x_label: String,
    /// y axis label, with units.
    pub y_label: String,
    /// The data.
    pub series: Vec<Series>,
    /// Filled regions, drawn under the series.
    pub regions: Vec<Region>,
    /// Horizontal reference lines.
    pub hlines: Vec<RefLine>,
    /// Vertical reference lines.
    pub vlines: Vec<RefLine>,
    /// Text drawn in red at the top of the plot (e.g. "joint 3 passes its limit").
    pub notes: Vec<String>,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Fixed x range; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the data.
    pub y_range: Option<(f64, f64)>,
    /// Same scale on both axes (shapes, paths).
    pub equal_aspect: bool,
    /// x tick labels as percentiles of `1/(1-p)` (HdrHistogram's percentile axis).
    pub percentile_x: bool,
    /// Where the legend goes.
    pub legend_lower: bool,
}

impl LinePlot {
    /// A plot with a title and axis labels.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        LinePlot { title: title.into(), x_label: x_label.into(), y_label: y_label.into(), ..Default::default() }
    }
    /// Add a series.
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
}

/// One series of a 3D plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Series3 {
    /// Legend entry; empty for none.
    pub name: String,
    /// Points `[x, y, z]` (m), z up.
    pub points: Vec<[f64; 3]>,
    /// Drawing style.
    pub style: Style,
    /// Colour; `None` picks the palette colour of the series' index.
    pub color: Option<RGBColor>,
}

/// A 3D chart (projected), z up.
#[derive(Clone, Debug, Default)]
pub struct Plot3d {
    /// Caption.
    pub title: String,
    /// Axis labels (x, y, z) with units.
    pub labels: [String; 3],
    /// The data.
    pub series: Vec<Series3>,
    /// Text in red under the caption.
    pub notes: Vec<String>,
    /// View yaw (rad).
    pub yaw: f64,
    /// View pitch (rad).
    pub pitch: f64,
}

/// What a figure file shows.
#[derive(Clone, Debug)]
pub enum Figure {
    /// One chart.
    Plot(LinePlot),
    /// Several charts side by side (`cols` per row) under a common title.
    Panels {
        /// Common title.
        title: String,
        /// Charts.
        panels: Vec<LinePlot>,
        /// Charts per row.
        cols: usize,
    },
    /// A 3D chart.
    ThreeD(Plot3d),
}

/// Default figure size (px).
pub const SIZE: (u32, u32) = (1100, 700);

/// Render `fig` as `<dir>/<name>.png` and `<dir>/<name>.svg`; returns both paths.
pub fn save(dir: &Path, name: &str, size: (u32, u32), fig: &Figure) -> Result<Vec<PathBuf>> {
    init_fonts()?;
    let png = dir.join(format!("{name}.png"));
    let svg = dir.join(format!("{name}.svg"));
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        render(&root, fig).with_context(|| format!("drawing {}", png.display()))?;
        root.present().map_err(|e| anyhow!("writing {}: {e}", png.display()))?;
    }
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        render(&root, fig).with_context(|| format!("drawing {}", svg.display()))?;
        root.present().map_err(|e| anyhow!("writing {}: {e}", svg.display()))?;
    }
    Ok(vec![png, svg])
}

/// Turn a plotters error into anyhow.
trait Pe<T> {
    fn pe(self) -> Result<T>;
}

impl<T, E: std::fmt::Display> Pe<T> for std::result::Result<T, E> {
    fn pe(self) -> Result<T> {
        self.map_err(|e| anyhow!("plotting: {e}"))
    }
}

fn render<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> Result<()> {
    root.fill(&WHITE).pe()?;
    match fig {
        Figure::Plot(p) => draw_plot(root, p),
        Figure::Panels { title, panels, cols } => {
            let area = root.titled(title, (FONT, 24).into_font().style(FontStyle::Bold)).pe()?;
            let cols = (*cols).max(1);
            let rows = panels.len().div_ceil(cols).max(1);
            for (a, p) in area.split_evenly((rows, cols)).iter().zip(panels) {
                draw_plot(a, p)?;
            }
            Ok(())
        }
        Figure::ThreeD(p) => draw_3d(root, p),
    }
}

/// Finite bounds of `values` padded by 5 %; a fallback when empty or flat.
fn bounds(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (1e-3, 1.0) } else { (0.0, 1.0) };
    }
    if log {
        let (lo, hi) = if hi / lo < 1.0001 { (lo / 2.0, hi * 2.0) } else { (lo, hi) };
        return (lo / 1.3, hi * 1.3);
    }
    if hi - lo < 1e-12 * lo.abs().max(1.0) {
        let d = lo.abs().max(1e-9) * 0.1;
        return (lo - d, hi + d);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

fn draw_plot<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &LinePlot) -> Result<()> {
    let xs = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.0))
        .chain(p.regions.iter().flat_map(|r| r.polygons.iter().flatten().map(|q| q.0)))
        .chain(p.vlines.iter().map(|l| l.value));
    let ys = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.1))
        .chain(p.regions.iter().flat_map(|r| r.polygons.iter().flatten().map(|q| q.1)))
        .chain(p.hlines.iter().map(|l| l.value));
    let (mut x0, mut x1) = p.x_range.unwrap_or_else(|| bounds(xs, p.log_x));
    let (mut y0, mut y1) = p.y_range.unwrap_or_else(|| bounds(ys, p.log_y));
    let (w, h) = area.dim_in_pixel();
    let (x_area, y_area) = (55u32, 80u32);
    if p.equal_aspect && !p.log_x && !p.log_y {
        // Pixels of the plotting area (approximate: caption, label areas, margins).
        let pw = (w.saturating_sub(y_area + 30)).max(10) as f64;
        let ph = (h.saturating_sub(x_area + 60)).max(10) as f64;
        let sx = (x1 - x0) / pw;
        let sy = (y1 - y0) / ph;
        if sx > sy {
            let c = 0.5 * (y0 + y1);
            y0 = c - 0.5 * sx * ph;
            y1 = c + 0.5 * sx * ph;
        } else {
            let c = 0.5 * (x0 + x1);
            x0 = c - 0.5 * sy * pw;
            x1 = c + 0.5 * sy * pw;
        }
    }
    match (p.log_x, p.log_y) {
        (false, false) => chart_2d(area, p, x0..x1, y0..y1, (x_area, y_area)),
        (true, false) => chart_2d(area, p, (x0..x1).log_scale(), y0..y1, (x_area, y_area)),
        (false, true) => chart_2d(area, p, x0..x1, (y0..y1).log_scale(), (x_area, y_area)),
        (true, true) => chart_2d(area, p, (x0..x1).log_scale(), (y0..y1).log_scale(), (x_area, y_area)),
    }
}

/// Tick label of a percentile axis: `v = 1/(1-p)` shown as `100 p %`.
pub fn percentile_label(v: f64) -> String {
    if v.is_nan() || v < 1.0 {
        return String::new();
    }
    let p = 100.0 * (1.0 - 1.0 / v);
    let digits = (v.log10().round() as i32 - 2).max(0) as usize;
    format!("{p:.digits$}%")
}

/// Plot `p` on the axes `xr`, `yr` (linear or log): caption, mesh, data, reference
/// lines, legend and notes; label areas of `x_area`, `y_area` px.
fn chart_2d<DB, X, Y>(
    area: &DrawingArea<DB, Shift>,
    p: &LinePlot,
    xr: X,
    yr: Y,
    (x_area, y_area): (u32, u32),
) -> Result<()>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FONT, 22).into_font().style(FontStyle::Bold))
        .margin(12)
        .x_label_area_size(x_area)
        .y_label_area_size(y_area)
        .build_cartesian_2d(xr, yr)
        .pe()?;
    let pct = |v: &f64| percentile_label(*v);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(&p.x_label)
        .y_desc(&p.y_label)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .light_line_style(RGBColor(235, 235, 235));
    if p.percentile_x {
        mesh.x_label_formatter(&pct);
    }
    mesh.draw().pe()?;

    draw_data_2d(&mut chart, p)?;
    draw_ref_lines_2d(&mut chart, p)?;
    let has_legend = p.series.iter().any(|s| !s.name.is_empty())
        || !p.regions.is_empty()
        || !p.hlines.is_empty()
        || !p.vlines.is_empty();
    if has_legend {
        chart
            .configure_series_labels()
            .position(if p.legend_lower { SeriesLabelPosition::LowerRight } else { SeriesLabelPosition::UpperRight })
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.5))
            .label_font((FONT, 15))
            .draw()
            .pe()?;
    }
    draw_notes(chart.plotting_area().strip_coord_spec(), &p.notes)
}

/// The plot's filled regions, then its series (non-finite points dropped), each with
/// its legend entry.
fn draw_data_2d<'a, DB, X, Y>(chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>, p: &LinePlot) -> Result<()>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    for r in &p.regions {
        let c = r.color;
        chart
            .draw_series(r.polygons.iter().map(|poly| Polygon::new(poly.clone(), c.filled())))
            .pe()?
            .label(&r.name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], c.filled()));
    }
    for (i, s) in p.series.iter().enumerate() {
        let c = s.color.unwrap_or_else(|| color(i));
        let runs = finite_runs(&s.points, |q| q.0.is_finite() && q.1.is_finite());
        let pts = runs.iter().flatten().copied();
        let anno = match s.style {
            Style::Line(wd) => {
                chart.draw_series(runs.iter().flat_map(|r| LineSeries::new(r.clone(), c.stroke_width(wd)))).pe()?
            }
            Style::Dashed(wd) => chart
                .draw_series(runs.iter().flat_map(|r| DashedLineSeries::new(r.clone(), 8, 5, c.stroke_width(wd))))
                .pe()?,
            Style::Dots(r) => chart.draw_series(pts.map(|q| Circle::new(q, r, c.filled()))).pe()?,
            Style::Crosses(r) => chart.draw_series(pts.map(|q| Cross::new(q, r, c.stroke_width(2)))).pe()?,
        };
        if !s.name.is_empty() {
            let style = s.style;
            anno.label(&s.name).legend(move |(x, y)| legend_glyph(style, c, x, y));
        }
    }
    Ok(())
}

/// The plot's dashed horizontal and vertical reference lines across the whole chart,
/// each with its legend entry (horizontal ones only when labelled).
fn draw_ref_lines_2d<'a, DB, X, Y>(chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>, p: &LinePlot) -> Result<()>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let (xs, ys) = (chart.x_range(), chart.y_range());
    for l in &p.hlines {
        let c = l.color;
        let anno = chart
            .draw_series(DashedLineSeries::new(vec![(xs.start, l.value), (xs.end, l.value)], 10, 6, c.stroke_width(2)))
            .pe()?;
        if !l.label.is_empty() {
            anno.label(&l.label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        }
    }
    for l in &p.vlines {
        let c = l.color;
        chart
            .draw_series(DashedLineSeries::new(vec![(l.value, ys.start), (l.value, ys.end)], 10, 6, c.stroke_width(2)))
            .pe()?
            .label(&l.label)
            .legend(move |(x, y)| PathElement::new(vec![(x + 10, y - 7), (x + 10, y + 7)], c.stroke_width(2)));
    }
    Ok(())
}

fn legend_glyph<DB: DrawingBackend>(style: Style, c: RGBColor, x: i32, y: i32) -> DynElement<'static, DB, (i32, i32)> {
    match style {
        Style::Line(w) => PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(w)).into_dyn(),
        Style::Dashed(w) => PathElement::new(vec![(x + 3, y), (x + 13, y)], c.stroke_width(w)).into_dyn(),
        Style::Dots(_) => Circle::new((x + 10, y), 4, c.filled()).into_dyn(),
        Style::Crosses(_) => Cross::new((x + 10, y), 5, c.stroke_width(2)).into_dyn(),
    }
}

fn draw_notes<DB: DrawingBackend>(area: DrawingArea<DB, Shift>, notes: &[String]) -> Result<()> {
    let style = (FONT, 17).into_font().style(FontStyle::Bold).color(&RGBColor(200, 0, 0));
    for (i, n) in notes.iter().enumerate() {
        let y = 8 + 22 * i as i32;
        let (w, _) = area.estimate_text_size(n, &style).pe()?;
        area.draw(&Rectangle::new([(6, y - 2), (14 + w as i32, y + 19)], WHITE.mix(0.85).filled())).pe()?;
        area.draw(&Text::new(n.clone(), (10, y), style.clone())).pe()?;
    }
    Ok(())
}

/// The centre of the finite points of a 3-D plot and the half span that gives all axes
/// equal spans around it.
fn bounds_3d(p: &Plot3d) -> ([f64; 3], f64) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for q in p.series.iter().flat_map(|s| s.points.iter()) {
        for k in 0..3 {
            if q[k].is_finite() {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
    }
    if !lo[0].is_finite() {
        lo = [0.0; 3];
        hi = [1.0; 3];
    }
    let span = (0..3).map(|k| hi[k] - lo[k]).fold(1e-6, f64::max) * 0.55;
    ([0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k])), span)
}

fn draw_3d<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, p: &Plot3d) -> Result<()> {
    // Equal spans on all axes around the data's centre (plot axes: x, z up, y).
    let (c, span) = bounds_3d(p);
    let r = |k: usize| (c[k] - span)..(c[k] + span);
    let mut chart = ChartBuilder::on(root)
        .caption(&p.title, (FONT, 22).into_font().style(FontStyle::Bold))
        .margin(20)
        .build_cartesian_3d(r(0), r(2), r(1))
        .pe()?;
    let (yaw, pitch) = (if p.yaw == 0.0 { 0.6 } else { p.yaw }, if p.pitch == 0.0 { 0.35 } else { p.pitch });
    chart.with_projection(|mut pb| {
        pb.yaw = yaw;
        pb.pitch = pitch;
        pb.scale = 0.8;
        pb.into_matrix()
    });
    chart
        .configure_axes()
        .label_style((FONT, 14))
        .light_grid_style(RGBColor(230, 230, 230))
        .max_light_lines(4)
        .draw()
        .pe()?;
    let map = |q: &[f64; 3]| (q[0], q[2], q[1]);
    for (i, s) in p.series.iter().enumerate() {
        let col = s.color.unwrap_or_else(|| color(i));
        let runs: Vec<Vec<(f64, f64, f64)>> = finite_runs(&s.points, |q| q.iter().all(|v| v.is_finite()))
            .into_iter()
            .map(|r| r.iter().map(map).collect())
            .collect();
        let pts: Vec<(f64, f64, f64)> = runs.iter().flatten().copied().collect();
        let anno = match s.style {
            Style::Line(w) => {
                chart.draw_series(runs.iter().flat_map(|r| LineSeries::new(r.clone(), col.stroke_width(w)))).pe()?
            }
            Style::Dashed(w) => chart
                .draw_series(runs.iter().flat_map(|r| DashedLineSeries::new(r.clone(), 8, 5, col.stroke_width(w))))
                .pe()?,
            Style::Dots(rad) => chart.draw_series(pts.into_iter().map(|q| Circle::new(q, rad, col.filled()))).pe()?,
            Style::Crosses(rad) => {
                chart.draw_series(pts.into_iter().map(|q| Cross::new(q, rad, col.stroke_width(2)))).pe()?
            }
        };
        if !s.name.is_empty() {
            let style = s.style;
            anno.label(&s.name).legend(move |(x, y)| legend_glyph(style, col, x, y));
        }
    }
    if p.series.iter().any(|s| !s.name.is_empty()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.5))
            .label_font((FONT, 15))
            .draw()
            .pe()?;
    }
    // Axis names beside the middle of each tick edge (plotters' 3D axes have no titles).
    let ends = [
        ((c[0], c[2] - span, c[1] + span), &p.labels[0], (-20, 34)),
        ((c[0] + span, c[2] - span, c[1]), &p.labels[1], (30, 24)),
        ((c[0] - span, c[2] + span, c[1] + span), &p.labels[2], (-30, -30)),
    ];
    let style = (FONT, 18).into_font().style(FontStyle::Bold).color(&BLACK);
    for (pt, label, (dx, dy)) in ends {
        let px = chart.as_coord_spec().translate(&pt);
        root.draw(&Text::new(label.clone(), (px.0 + dx, px.1 + dy), style.clone())).pe()?;
    }
    draw_notes(root.margin(36, 0, 0, 0), &p.notes)
}

/// Points `(1/(1-p), latency in us)` of a histogram of nanoseconds, as HdrHistogram's
/// percentile output: a few steps per halving of `1 - p`, ending at the maximum.
pub fn percentile_points(hist: &Histogram<u64>) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    if hist.is_empty() {
        return out;
    }
    let max_x = (hist.len() as f64).max(10.0);
    for iv in hist.iter_quantiles(5) {
        let q = iv.quantile_iterated_to();
        let x = if q >= 1.0 { max_x } else { (1.0 / (1.0 - q)).min(max_x) };
        let v = hist.highest_equivalent(iv.value_iterated_to()) as f64 / 1e3;
        out.push((x, v));
    }
    out.push((max_x, hist.max() as f64 / 1e3));
    out
}

/// A percentile plot (latency in us vs percentile, log `1/(1-p)` axis) of histograms of
/// nanosecond values, with a dashed deadline line (us).
pub fn percentile_plot(title: &str, hists: &[(String, &Histogram<u64>)], deadline_us: Option<f64>) -> LinePlot {
    let mut p = LinePlot::new(title, "percentile (log axis of 1/(1-p))", "latency (µs)");
    p.log_x = true;
    p.log_y = true;
    p.percentile_x = true;
    p.legend_lower = false;
    for (name, h) in hists {
        let mut label = name.clone();
        if !h.is_empty() {
            label = format!(
                "{name}: p50 {:.1}, p99 {:.1}, p99.9 {:.1}, max {:.1} µs",
                h.value_at_quantile(0.5) as f64 / 1e3,
                h.value_at_quantile(0.99) as f64 / 1e3,
                h.value_at_quantile(0.999) as f64 / 1e3,
                h.max() as f64 / 1e3
            );
        }
        p.series.push(Series::line(label, percentile_points(h)));
    }
    let max_x = hists.iter().map(|(_, h)| (h.len() as f64).max(10.0)).fold(10.0, f64::max);
    p.x_range = Some((1.0, max_x * 1.5));
    if let Some(d) = deadline_us.filter(|d| d.is_finite() && *d > 0.0) {
        p.hlines.push(RefLine { value: d, label: format!("deadline {d:.0} µs"), color: RGBColor(200, 0, 0) });
    }
    p
}

/// The runs of consecutive points that `ok` accepts: a line breaks where a point is
/// missing (a NaN, an empty cell), it is not drawn across the gap.
fn finite_runs<P: Copy>(points: &[P], ok: impl Fn(&P) -> bool) -> Vec<Vec<P>> {
    points.split(|p| !ok(p)).filter(|r| !r.is_empty()).map(<[P]>::to_vec).collect()
}

/// A histogram of non-negative nanosecond values (NaN and negatives skipped).
pub fn histogram_ns(values: impl Iterator<Item = f64>) -> Result<Histogram<u64>> {
    let mut h = Histogram::<u64>::new_with_bounds(1, 3_600_000_000_000, 3).context("creating a histogram")?;
    for v in values.filter(|v| v.is_finite() && *v >= 0.0) {
        h.saturating_record(v.round() as u64);
    }
    Ok(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_breaks_at_a_missing_point() {
        let nan = f64::NAN;
        let pts = [(0.0, 1.0), (1.0, 2.0), (2.0, nan), (nan, 0.0), (4.0, 3.0), (5.0, nan)];
        let runs = finite_runs(&pts, |q| q.0.is_finite() && q.1.is_finite());
        assert_eq!(runs, vec![vec![(0.0, 1.0), (1.0, 2.0)], vec![(4.0, 3.0)]]);
        assert!(finite_runs(&[(nan, nan)], |q: &(f64, f64)| q.0.is_finite()).is_empty());
    }

    #[test]
    fn percentile_labels() {
        assert_eq!(percentile_label(1.0), "0%");
        assert_eq!(percentile_label(10.0), "90%");
        assert_eq!(percentile_label(100.0), "99%");
        assert_eq!(percentile_label(1000.0), "99.9%");
        assert_eq!(percentile_label(1e4), "99.99%");
        assert_eq!(percentile_label(0.5), "");
    }

    #[test]
    fn percentile_points_end_at_the_maximum() {
        let h = histogram_ns((1..=10_000).map(|v| v as f64 * 100.0)).unwrap();
        let pts = percentile_points(&h);
        assert!(pts.len() > 10);
        let last = pts.last().unwrap();
        assert!((last.1 - 1000.0).abs() < 1.0, "{last:?}");
        assert!(pts.windows(2).all(|w| w[1].0 >= w[0].0 && w[1].1 >= w[0].1));
    }

    #[test]
    fn bounds_handle_flat_and_empty_data() {
        assert_eq!(bounds(std::iter::empty(), false), (0.0, 1.0));
        let (lo, hi) = bounds([2.0, 2.0].into_iter(), false);
        assert!(lo < 2.0 && hi > 2.0);
        let (lo, hi) = bounds([0.0, 1e-6, 1e-3].into_iter(), true);
        assert!(lo > 0.0 && lo < 1e-6 && hi > 1e-3);
    }
}
