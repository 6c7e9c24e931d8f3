//! Line charts as PNG files, drawn by our own code over the `png` encoder: the training curve
//! here, and the latency-by-percentile plots of the benchmark suite.

use std::path::{Path, PathBuf};

mod font;

/// Why a chart could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The file could not be written.
    #[error("{path}: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
}

/// An RGB colour.
pub type Rgb = [u8; 3];

/// Distinct colours for series, in order.
pub const PALETTE: [Rgb; 5] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
];

/// One line of a chart.
pub struct Series {
    /// Its name in the legend.
    pub name: String,
    /// Its points (x, y); non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
}

/// How an axis maps values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// Linear.
    Linear,
    /// Base-10 logarithmic (values must be > 0).
    Log,
}

/// A line chart.
pub struct Chart {
    /// Title, above the plot.
    pub title: String,
    /// Label of the horizontal axis.
    pub x_label: String,
    /// Label of the vertical axis.
    pub y_label: String,
    /// Horizontal scale.
    pub x_scale: Scale,
    /// Vertical scale.
    pub y_scale: Scale,
    /// The lines.
    pub series: Vec<Series>,
}

const WIDTH: usize = 900;
const HEIGHT: usize = 560;
const LEFT: usize = 90;
const RIGHT: usize = 30;
const TOP: usize = 64;
const BOTTOM: usize = 70;
/// Font pixels are drawn as 2 × 2 image pixels.
const TEXT_SCALE: usize = 2;

struct Canvas {
    pixels: Vec<u8>,
}

impl Canvas {
    fn new() -> Self {
        Self {
            pixels: vec![255; WIDTH * HEIGHT * 3],
        }
    }

    fn set(&mut self, x: i64, y: i64, colour: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < WIDTH && (y as usize) < HEIGHT {
            let i = (y as usize * WIDTH + x as usize) * 3;
            self.pixels[i..i + 3].copy_from_slice(&colour);
        }
    }

    /// A line of width 2 from (x0, y0) to (x1, y1).
    fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), colour: Rgb) {
        let steps = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                self.set(x as i64 + dx, y as i64 + dy, colour);
            }
        }
    }

    /// `text` with its top-left corner at (x, y).
    fn text(&mut self, x: usize, y: usize, text: &str, colour: Rgb) {
        for (k, c) in text.chars().enumerate() {
            let rows = font::glyph(c);
            for (r, bits) in rows.iter().enumerate() {
                for col in 0..5 {
                    if bits & (0x10 >> col) != 0 {
                        for (sx, sy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                            let px = x + (k * font::ADVANCE + col) * TEXT_SCALE + sx;
                            let py = y + r * TEXT_SCALE + sy;
                            self.set(px as i64, py as i64, colour);
                        }
                    }
                }
            }
        }
    }

    fn text_width(text: &str) -> usize {
        text.chars().count() * font::ADVANCE * TEXT_SCALE
    }

    fn save(&self, path: &Path) -> Result<(), PlotError> {
        let error = |reason: String| PlotError::Write {
            path: path.into(),
            reason,
        };
        let file = std::fs::File::create(path).map_err(|e| error(e.to_string()))?;
        let mut encoder =
            png::Encoder::new(std::io::BufWriter::new(file), WIDTH as u32, HEIGHT as u32);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(|e| error(e.to_string()))?;
        writer
            .write_image_data(&self.pixels)
            .map_err(|e| error(e.to_string()))
    }
}

/// An axis: the value range and how it maps onto pixels.
struct Axis {
    scale: Scale,
    low: f64,
    high: f64,
    from_px: f64,
    to_px: f64,
}

impl Axis {
    fn new(scale: Scale, values: impl Iterator<Item = f64>, from_px: f64, to_px: f64) -> Self {
        let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.map(|v| forward(scale, v)).filter(|v| v.is_finite()) {
            low = low.min(v);
            high = high.max(v);
        }
        if !low.is_finite() {
            (low, high) = (0.0, 1.0);
        }
        if high - low < 1e-12 {
            (low, high) = (low - 0.5, high + 0.5);
        }
        let pad = if scale == Scale::Linear {
            0.05 * (high - low)
        } else {
            0.0
        };
        Self {
            scale,
            low: low - pad,
            high: high + pad,
            from_px,
            to_px,
        }
    }

    fn px(&self, value: f64) -> f64 {
        let t = (forward(self.scale, value) - self.low) / (self.high - self.low);
        self.from_px + t * (self.to_px - self.from_px)
    }

    /// Tick values: powers of ten on a log axis, 1-2-5 steps on a linear one.
    fn ticks(&self) -> Vec<f64> {
        match self.scale {
            Scale::Log => {
                // Over few decades, 2 and 5 times each power too.
                let multiples: &[f64] = if self.high - self.low < 3.0 {
                    &[1.0, 2.0, 5.0]
                } else {
                    &[1.0]
                };
                (self.low.floor() as i32..=self.high.ceil() as i32)
                    .flat_map(|e| multiples.iter().map(move |m| m * 10f64.powi(e)))
                    .filter(|v| (self.low..=self.high).contains(&v.log10()))
                    .collect()
            }
            Scale::Linear => {
                let raw = (self.high - self.low) / 6.0;
                let magnitude = 10f64.powf(raw.log10().floor());
                let step = [1.0, 2.0, 5.0, 10.0]
                    .iter()
                    .map(|m| m * magnitude)
                    .find(|s| *s >= raw)
                    .unwrap_or(10.0 * magnitude);
                let first = (self.low / step).ceil() as i64;
                let last = (self.high / step).floor() as i64;
                (first..=last).map(|k| k as f64 * step).collect()
            }
        }
    }
}

fn forward(scale: Scale, v: f64) -> f64 {
    match scale {
        Scale::Linear => v,
        Scale::Log if v > 0.0 => v.log10(),
        Scale::Log => f64::NAN,
    }
}

/// A tick label: short, without trailing zeros.
fn label(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.0e}")
    } else {
        let text = format!("{v:.3}");
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

impl Chart {
    /// Draws the chart into a PNG file at `path`.
    pub fn save(&self, path: &Path) -> Result<(), PlotError> {
        let mut canvas = Canvas::new();
        let points = || self.series.iter().flat_map(|s| s.points.iter());
        let x = Axis::new(
            self.x_scale,
            points().map(|p| p.0),
            LEFT as f64,
            (WIDTH - RIGHT) as f64,
        );
        let y = Axis::new(
            self.y_scale,
            points().map(|p| p.1),
            (HEIGHT - BOTTOM) as f64,
            TOP as f64,
        );
        self.frame(&mut canvas, &x, &y);
        for (k, series) in self.series.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            let visible: Vec<(f64, f64)> = series
                .points
                .iter()
                .filter(|(a, b)| {
                    forward(x.scale, *a).is_finite() && forward(y.scale, *b).is_finite()
                })
                .map(|(a, b)| (x.px(*a), y.px(*b)))
                .collect();
            for pair in visible.windows(2) {
                canvas.line(pair[0], pair[1], colour);
            }
        }
        self.legend(&mut canvas);
        canvas.save(path)
    }

    /// Series names in a boxed legend at the top right of the plot.
    fn legend(&self, canvas: &mut Canvas) {
        let text_w = self
            .series
            .iter()
            .map(|s| Canvas::text_width(&s.name))
            .max()
            .unwrap_or(0);
        let (w, h) = (text_w + 60, 20 * self.series.len() + 8);
        let (x0, y0) = (WIDTH - RIGHT - w - 8, TOP + 8);
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                canvas.set(x as i64, y as i64, [255, 255, 255]);
            }
        }
        for (k, series) in self.series.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            let line_y = (y0 + 11 + 20 * k) as f64;
            canvas.line(
                ((x0 + 8) as f64, line_y),
                ((x0 + 40) as f64, line_y),
                colour,
            );
            canvas.text(x0 + 50, y0 + 5 + 20 * k, &series.name, [40, 40, 40]);
        }
    }

    fn frame(&self, canvas: &mut Canvas, x: &Axis, y: &Axis) {
        let ink = [40, 40, 40];
        let grid = [225, 225, 225];
        let (left, right) = (LEFT as f64, (WIDTH - RIGHT) as f64);
        let (top, bottom) = (TOP as f64, (HEIGHT - BOTTOM) as f64);
        for t in x.ticks() {
            let px = x.px(t);
            canvas.line((px, top), (px, bottom), grid);
            let text = label(t);
            let w = Canvas::text_width(&text);
            canvas.text(
                (px as usize).saturating_sub(w / 2),
                HEIGHT - BOTTOM + 8,
                &text,
                ink,
            );
        }
        for t in y.ticks() {
            let py = y.px(t);
            canvas.line((left, py), (right, py), grid);
            let text = label(t);
            let w = Canvas::text_width(&text);
            canvas.text(
                LEFT.saturating_sub(w + 8),
                (py as usize).saturating_sub(7),
                &text,
                ink,
            );
        }
        for (a, b) in [
            ((left, top), (right, top)),
            ((left, bottom), (right, bottom)),
            ((left, top), (left, bottom)),
            ((right, top), (right, bottom)),
        ] {
            canvas.line(a, b, ink);
        }
        let title_w = Canvas::text_width(&self.title);
        canvas.text((WIDTH.saturating_sub(title_w)) / 2, 8, &self.title, ink);
        let x_w = Canvas::text_width(&self.x_label);
        canvas.text(
            (WIDTH.saturating_sub(x_w)) / 2,
            HEIGHT - 30,
            &self.x_label,
            ink,
        );
        canvas.text(8, TOP - 24, &self.y_label, ink);
    }
}
