//! Line charts (Fig. 3a), box plots (Fig. 7) and polar curves (Fig. 6a), drawn with plotters
//! into PNG files. Axis names go into the caption: rotated text is not drawn with the
//! bundled-font backend (plotters#655).

use std::path::Path;

use plotters::coord::Shift;
use plotters::data::Quartiles;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::plot::{Chart2d, draw_atomically, drawing_error, init_fonts};

/// A curve of a [`LineChart`].
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
}

/// Curves over one pair of axes.
#[derive(Debug, Clone, Default)]
pub struct LineChart {
    /// Caption, with the axis names.
    pub title: String,
    /// Curves.
    pub series: Vec<Series>,
    /// Marked points `(x, y, colour)`.
    pub markers: Vec<(f64, f64, RGBColor)>,
    /// Same scale on both axes (a polar plot, a path).
    pub equal_axes: bool,
}

/// One group of a [`BoxChart`]: a name under the axis and one box per colour.
#[derive(Debug, Clone)]
pub struct BoxGroup {
    /// Name shown under the group.
    pub name: String,
    /// `(colour, values)` boxes side by side.
    pub boxes: Vec<(RGBColor, Vec<f64>)>,
}

/// Box plots (median, quartiles, whiskers at 1.5 IQR, outliers as dots).
#[derive(Debug, Clone, Default)]
pub struct BoxChart {
    /// Caption, with the axis names.
    pub title: String,
    /// Groups, left to right.
    pub groups: Vec<BoxGroup>,
    /// Legend: `(colour, meaning)`.
    pub legend: Vec<(RGBColor, String)>,
    /// A horizontal reference line (e.g. a target), if any.
    pub reference: Option<f64>,
}

fn prepare(path: &Path) -> Result<()> {
    init_fonts();
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(|source| Error::Io {
            path: parent.display().to_string(),
            source,
        })?;
    }
    Ok(())
}

fn plot_error(path: &Path) -> impl Fn(String) -> Error + '_ {
    move |why| Error::Plot {
        path: path.display().to_string(),
        why,
    }
}

/// Draws `draw_on` into a PNG of `size` pixels at `path`, written atomically.
fn draw_png(
    path: &Path,
    size: (u32, u32),
    draw_on: impl FnOnce(DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), String>,
) -> Result<()> {
    prepare(path)?;
    draw_atomically(path, |temp| {
        let root = BitMapBackend::new(temp, size).into_drawing_area();
        draw_on(root).map_err(plot_error(path))
    })
}

/// The legend of the series drawn with labels, in a framed box at `position`.
fn draw_series_labels<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart2d<'a, DB>,
    position: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .position(position)
        .draw()
        .map_err(drawing_error)
}

fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (lo - pad, hi + pad)
}

impl LineChart {
    /// Draws the chart as a PNG of `width x height` pixels.
    pub fn draw(&self, path: &Path, width: u32, height: u32) -> Result<()> {
        draw_png(path, (width, height), |root| self.draw_on(root))
    }

    fn draw_on<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let all = || {
            self.series
                .iter()
                .flat_map(|s| s.points.iter().copied())
                .chain(self.markers.iter().map(|&(x, y, _)| (x, y)))
        };
        let (mut x0, mut x1) = span(all().map(|p| p.0));
        let (mut y0, mut y1) = span(all().map(|p| p.1));
        if self.equal_axes {
            let (w, h) = root.dim_in_pixel();
            let aspect = f64::from(w.max(1)) / f64::from(h.max(1));
            let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
            let half_x = ((x1 - x0) / 2.0).max((y1 - y0) / 2.0 * aspect);
            let half_y = half_x / aspect;
            (x0, x1, y0, y1) = (cx - half_x, cx + half_x, cy - half_y, cy + half_y);
        }
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, ("sans-serif", 20))
            .margin(14)
            .x_label_area_size(30)
            .y_label_area_size(55)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e)?;
        for s in &self.series {
            let color = s.color;
            chart
                .draw_series(LineSeries::new(
                    s.points.iter().copied(),
                    color.stroke_width(2),
                ))
                .map_err(e)?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        chart
            .draw_series(
                self.markers
                    .iter()
                    .map(|&(x, y, c)| Circle::new((x, y), 6, c.filled())),
            )
            .map_err(e)?;
        if self.series.iter().any(|s| !s.label.is_empty()) {
            draw_series_labels(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        root.present().map_err(e)
    }
}

impl BoxChart {
    /// Draws the chart as a PNG of `width x height` pixels.
    pub fn draw(&self, path: &Path, width: u32, height: u32) -> Result<()> {
        draw_png(path, (width, height), |root| self.draw_on(root))
    }

    /// The chart on `root`: the groups' boxes over the reference line, the legend.
    fn draw_on<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(drawing_error)?;
        let names: Vec<String> = self.groups.iter().map(|g| g.name.clone()).collect();
        let mut chart = self.chart(&root, &names)?;
        let n = self.groups.len().max(1) as f64;
        if let Some(r) = self.reference {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(-0.5, r), (n - 0.5, r)],
                    RGBColor(120, 120, 120).stroke_width(1),
                )))
                .map_err(drawing_error)?;
        }
        for (gi, g) in self.groups.iter().enumerate() {
            let k = g.boxes.len().max(1) as f64;
            let width = 0.7 / k;
            for (bi, (color, values)) in g.boxes.iter().enumerate() {
                if values.is_empty() {
                    continue;
                }
                let cx = gi as f64 - 0.35 + width * (bi as f64 + 0.5);
                draw_box(&mut chart, cx, width, *color, values)?;
            }
        }
        for (color, meaning) in &self.legend {
            let color = *color;
            chart
                .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                .map_err(drawing_error)?
                .label(meaning.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(3))
                });
        }
        if !self.legend.is_empty() {
            draw_series_labels(&mut chart, SeriesLabelPosition::UpperLeft)?;
        }
        root.present().map_err(drawing_error)
    }

    /// The chart on `root` over every value and the reference, the groups named by `names`
    /// under the axis.
    fn chart<'a, DB: DrawingBackend>(
        &self,
        root: &'a DrawingArea<DB, Shift>,
        names: &[String],
    ) -> Result<Chart2d<'a, DB>, String> {
        let values = self
            .groups
            .iter()
            .flat_map(|g| g.boxes.iter().flat_map(|(_, v)| v.iter().copied()))
            .chain(self.reference);
        let (y0, y1) = span(values);
        let n = self.groups.len().max(1) as f64;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 20))
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..n - 0.5, y0..y1)
            .map_err(drawing_error)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE.mix(0.0))
            .x_labels(self.groups.len().max(1))
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 {
                    names.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .draw()
            .map_err(drawing_error)?;
        Ok(chart)
    }
}

/// One box of `values` (not empty) centred at `cx`, `width` wide: the quartiles' box, the
/// median, the whiskers to the farthest values within 1.5 IQR, the values beyond as dots.
fn draw_box<DB: DrawingBackend>(
    chart: &mut Chart2d<'_, DB>,
    cx: f64,
    width: f64,
    color: RGBColor,
    values: &[f64],
) -> Result<(), String> {
    let q = Quartiles::new(values);
    let [lo_fence, q1, med, q3, hi_fence] = q.values().map(f64::from);
    let inside: Vec<f64> = values
        .iter()
        .copied()
        .filter(|&v| v >= lo_fence && v <= hi_fence)
        .collect();
    let (w_lo, w_hi) = inside
        .iter()
        .fold((q1, q3), |(a, b), &v| (a.min(v), b.max(v)));
    let half = width * 0.4;
    let style = color.stroke_width(2);
    chart
        .draw_series([
            PathElement::new(vec![(cx - half, q1), (cx + half, q1)], style),
            PathElement::new(vec![(cx - half, q3), (cx + half, q3)], style),
            PathElement::new(vec![(cx - half, q1), (cx - half, q3)], style),
            PathElement::new(vec![(cx + half, q1), (cx + half, q3)], style),
            PathElement::new(
                vec![(cx - half, med), (cx + half, med)],
                color.stroke_width(3),
            ),
            PathElement::new(vec![(cx, q3), (cx, w_hi)], color.stroke_width(1)),
            PathElement::new(vec![(cx, q1), (cx, w_lo)], color.stroke_width(1)),
            PathElement::new(
                vec![(cx - half / 2.0, w_hi), (cx + half / 2.0, w_hi)],
                color.stroke_width(1),
            ),
            PathElement::new(
                vec![(cx - half / 2.0, w_lo), (cx + half / 2.0, w_lo)],
                color.stroke_width(1),
            ),
        ])
        .map_err(drawing_error)?;
    chart
        .draw_series(
            values
                .iter()
                .filter(|&&v| v < lo_fence || v > hi_fence)
                .map(|&v| Circle::new((cx, v), 2, color.filled())),
        )
        .map_err(drawing_error)?;
    Ok(())
}
