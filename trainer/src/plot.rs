//! PNG plots of training and evaluation, after Pfeiffer et al. 2018:
//!
//! - [`curves`]: success and crash rates against iteration, smoothed over a trailing window
//!   (Fig. 4 smooths them over 20 iterations), from training-metrics CSV files ([`read_metrics`]),
//!   and the success of the mean action on the selection set where a run scored it
//!   ([`crate::rl::selection`]);
//! - [`eval_bars`]: success / timeout / crash per model as stacked bars, overall and per map
//!   (Fig. 6), from `trainer eval --json` reports ([`read_eval`]).
//!
//! Text is drawn with a font embedded in the binary: a CI machine may have no system fonts.

use crate::rl::selection::Score;
use navsim::evaluation::{Report, Summary};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::collections::BTreeSet;
use std::error::Error;
use std::fmt;
use std::path::{Path, PathBuf};

/// Rolling-mean window of [`curves`], in iterations: Fig. 4 smooths over 20.
pub const DEFAULT_WINDOW: usize = 20;
/// Width and height of every plot, in pixels.
pub const SIZE: (u32, u32) = (1000, 600);

/// DejaVu Sans (Bitstream Vera licence, see `assets/fonts/LICENSE`).
static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
const SUCCESS: RGBColor = RGBColor(46, 160, 67);
const TIMEOUT: RGBColor = RGBColor(245, 150, 30);
const CRASH: RGBColor = RGBColor(214, 39, 40);
/// One colour per run (cycled): matplotlib's ten-colour `tab10` cycle, distinct hues, none of
/// them white, enough for the reproduction's seven RL runs to differ.
const RUNS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
];

/// The columns of a training-metrics CSV that the plots read. Columns are found by header name,
/// so files may hold others (the trainer writes `iteration,episodes,steps,success_rate,...`).
#[derive(Clone, Debug, PartialEq)]
pub struct MetricsRow {
    /// Training iteration.
    pub iteration: u64,
    /// Fraction of the iteration's episodes that reached the target.
    pub success_rate: f64,
    /// Fraction of the iteration's episodes that ended in a collision.
    pub crash_rate: f64,
}

/// Why a metrics CSV could not be read; every variant names the file.
#[derive(Debug)]
pub enum MetricsError {
    /// The file could not be read.
    Io(PathBuf, std::io::Error),
    /// The header (line 1) lacks a column.
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column not found.
        column: &'static str,
    },
    /// A row has not as many fields as the header.
    FieldCount {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Fields in the header.
        expected: usize,
        /// Fields in the row.
        found: usize,
    },
    /// A cell does not parse as the column's type.
    BadValue {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// The cell's column.
        column: &'static str,
        /// The cell.
        value: String,
    },
}

impl fmt::Display for MetricsError {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self {
            Self::Io(path, e) => write!(f, "{}: {e}", path.display()),
            Self::MissingColumn { path, column } => {
                write!(f, "{}:1: no column `{column}` in the header", path.display())
            }
            Self::FieldCount { path, line, expected, found } => {
                write!(f, "{}:{line}: {found} fields, the header has {expected}", path.display())
            }
            Self::BadValue { path, line, column, value } => {
                write!(f, "{}:{line}: column `{column}`: cannot parse {value:?}", path.display())
            }
        }
    }
}

impl Error for MetricsError {
    fn source(&self) -> Option<&(dyn Error + 'static)> {
        match self {
            Self::Io(_, e) => Some(e),
            _ => None,
        }
    }
}

/// The columns [`MetricsRow`] holds, in its field order.
const COLUMNS: [&str; 3] = ["iteration", "success_rate", "crash_rate"];

/// Reads a training-metrics CSV: a header line, then comma-separated rows (blank lines skipped).
pub fn read_metrics(path: &Path) -> Result<Vec<MetricsRow>, MetricsError> {
    let text = std::fs::read_to_string(path).map_err(|e| MetricsError::Io(path.into(), e))?;
    parse_metrics(&text, path)
}

/// [`read_metrics`] on text already read; `path` only names the file in errors.
pub fn parse_metrics(text: &str, path: &Path) -> Result<Vec<MetricsRow>, MetricsError> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
    let header: Vec<&str> = lines.next().map_or(vec![], |(_, l)| l.split(',').map(str::trim).collect());
    let index = |column: &'static str| {
        header
            .iter()
            .position(|&h| h == column)
            .ok_or(MetricsError::MissingColumn { path: path.into(), column })
    };
    let columns: Vec<usize> = COLUMNS.into_iter().map(index).collect::<Result<_, _>>()?;
    let mut rows = Vec::new();
    for (line, text) in lines.filter(|(_, l)| !l.trim().is_empty()) {
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        if fields.len() != header.len() {
            let (expected, found) = (header.len(), fields.len());
            return Err(MetricsError::FieldCount { path: path.into(), line, expected, found });
        }
        let cell = |k: usize| fields[columns[k]];
        let bad = |k: usize| MetricsError::BadValue {
            path: path.into(),
            line,
            column: COLUMNS[k],
            value: cell(k).into(),
        };
        rows.push(MetricsRow {
            iteration: cell(0).parse().map_err(|_| bad(0))?,
            success_rate: cell(1).parse().map_err(|_| bad(1))?,
            crash_rate: cell(2).parse().map_err(|_| bad(2))?,
        });
    }
    Ok(rows)
}

/// Trailing rolling mean: element `i` averages `values[i + 1 - window ..= i]`, or all of
/// `values[..= i]` while fewer than `window` exist, so the curve starts at the first iteration
/// instead of `window` iterations late. A window of 0 counts as 1.
pub fn rolling_mean(values: &[f64], window: usize) -> Vec<f64> {
    let window = window.max(1);
    (0..values.len())
        .map(|i| {
            let span = &values[(i + 1).saturating_sub(window)..=i];
            span.iter().sum::<f64>() / span.len() as f64
        })
        .collect()
}

/// Rasterises `draw` on a white [`SIZE`] canvas and writes it to `out` as an RGB PNG, through
/// the workspace's `png` rather than plotters' `image`-based encoder (a smaller build).
fn render<F>(out: &Path, draw: F) -> Result<(), Box<dyn Error>>
where
    F: FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<(), Box<dyn Error>>,
{
    static REGISTER: std::sync::Once = std::sync::Once::new();
    // plotters looks fonts up by family name; every style here asks for "sans-serif".
    REGISTER.call_once(|| {
        let registered = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
        assert!(registered.is_ok(), "the embedded font does not parse");
    });
    let (width, height) = SIZE;
    let mut pixels = vec![0u8; 3 * width as usize * height as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(&pixels)?;
    writer.finish()?;
    navsim::files::write_atomically(out, &bytes).map_err(|e| format!("{}: {e}", out.display()).into())
}

/// One run of [`curves`]: its label, its training metrics and the scores of its mean action
/// (empty for a run without a selection).
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// `metrics.csv`.
    pub metrics: Vec<MetricsRow>,
    /// `selection.csv`.
    pub mean_action: Vec<Score>,
}

impl Curve {
    /// A run without mean-action scores.
    pub fn training(label: String, metrics: Vec<MetricsRow>) -> Self {
        Curve { label, metrics, mean_action: Vec::new() }
    }
}

/// Reads a run's `selection.csv` ([`crate::rl::run::SELECTION`]).
pub fn read_selection(path: &Path) -> Result<Vec<Score>, Box<dyn Error>> {
    let mut reader = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let rows = reader.deserialize().collect::<Result<Vec<Score>, _>>();
    Ok(rows.map_err(|e| format!("{}: {e}", path.display()))?)
}

/// Training curves (Fig. 4): per run, the rolling means over `window` iterations of the
/// success rate (solid) and the crash rate (dashed) of the sampled actions against iteration,
/// one colour per run, and the mean action's success on the selection set (dotted, with a
/// mark at every score) where the run has one.
pub fn curves(runs: &[Curve], window: usize, out: &Path) -> Result<(), Box<dyn Error>> {
    let iterations = runs.iter().flat_map(|run| run.metrics.iter().map(|r| r.iteration));
    let first = iterations.clone().min().unwrap_or(0) as f64;
    let last = (iterations.max().unwrap_or(0) as f64).max(first + 1.0);
    render(out, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(format!("Success and crash rate, mean over {window} iterations"), ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .build_cartesian_2d(first..last, 0.0..1.0)?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_desc("rate")
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()?;
        for (i, Curve { label, metrics: rows, mean_action }) in runs.iter().enumerate() {
            let colour = RUNS[i % RUNS.len()];
            let x: Vec<f64> = rows.iter().map(|r| r.iteration as f64).collect();
            let smooth = |rate: fn(&MetricsRow) -> f64| {
                let y = rolling_mean(&rows.iter().map(rate).collect::<Vec<_>>(), window);
                x.iter().copied().zip(y).collect::<Vec<_>>()
            };
            let style = colour.stroke_width(2);
            chart
                .draw_series(LineSeries::new(smooth(|r| r.success_rate), style))?
                .label(format!("{label} success"))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], style));
            chart
                .draw_series(DashedLineSeries::new(smooth(|r| r.crash_rate), 8, 5, style))?
                .label(format!("{label} crash"))
                .legend(move |(x, y)| {
                    // Two dashes, so that the legend tells the crash line from the success one.
                    EmptyElement::at((x, y))
                        + PathElement::new([(0, 0), (9, 0)], style)
                        + PathElement::new([(15, 0), (24, 0)], style)
                });
            if !mean_action.is_empty() {
                let points: Vec<(f64, f64)> =
                    mean_action.iter().map(|s| (s.iteration as f64, s.success)).collect();
                chart
                    .draw_series(DashedLineSeries::new(points.clone(), 2, 4, style))?
                    .label(format!("{label} mean action success (selection set)"))
                    .legend(move |(x, y)| EmptyElement::at((x, y)) + Circle::new((12, 0), 3, style.filled()));
                chart.draw_series(points.into_iter().map(|p| Circle::new(p, 3, style.filled())))?;
            }
        }
        chart
            .configure_series_labels()
            // Success rises to the top right, crashes fall to the bottom right: keep the middle.
            .position(SeriesLabelPosition::MiddleRight)
            .label_font(("sans-serif", 15))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    })
}

/// Reads a `trainer eval --json` report.
pub fn read_eval(path: &Path) -> Result<Report, Box<dyn Error>> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?)
}

/// Evaluation bars (Fig. 6): per model a horizontal bar stacking success / timeout / crash
/// (green / orange / red). With several maps among the reports, one group of bars per map, then
/// the overall group; otherwise the overall group alone.
pub fn eval_bars(results: &[(String, Report)], out: &Path) -> Result<(), Box<dyn Error>> {
    let maps: BTreeSet<&String> = results.iter().flat_map(|(_, r)| r.maps.keys()).collect();
    let mut bars: Vec<(String, Option<&Summary>)> = Vec::new();
    if maps.len() > 1 {
        for &map in &maps {
            for (model, report) in results {
                bars.push((format!("{map}: {model}"), report.maps.get(map)));
            }
            bars.push((String::new(), None)); // a gap between groups
        }
    }
    for (model, report) in results {
        let label = if maps.len() > 1 { format!("overall: {model}") } else { model.clone() };
        bars.push((label, Some(&report.overall)));
    }
    if results.is_empty() {
        return Err("no evaluation results to plot".into());
    }
    // At least six bar heights, so that a lone bar is not a slab.
    let n = bars.len().max(6) as f64;
    render(out, |canvas| {
        let titled = canvas.titled("Evaluation: success / timeout / crash", ("sans-serif", 24))?;
        let (legend, body) = titled.split_vertically(40);
        let categories = [("success", SUCCESS), ("timeout", TIMEOUT), ("crash", CRASH)];
        for (i, (name, colour)) in categories.iter().enumerate() {
            let x = 330 + 130 * i as i32;
            legend.draw(&Rectangle::new([(x, 12), (x + 18, 30)], colour.filled()))?;
            legend.draw(&Text::new(*name, (x + 24, 12), ("sans-serif", 18)))?;
        }
        // Bar labels are drawn by hand beside their bars: plotters' own y labels sit where its
        // tick heuristics put them, and its categorical axis mishandles a single category.
        let label_style = TextStyle::from(("sans-serif", 15)).pos(Pos::new(HPos::Right, VPos::Center));
        let mut widest = 0;
        for (label, _) in &bars {
            widest = widest.max(canvas.estimate_text_size(label, &label_style)?.0);
        }
        let mut chart = ChartBuilder::on(&body)
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(widest + 20)
            .build_cartesian_2d(0.0..1.0, 0.0..n)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(0)
            .x_desc("fraction of episodes")
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()?;
        let centred = TextStyle::from(("sans-serif", 14)).pos(Pos::new(HPos::Center, VPos::Center));
        for (k, (label, result)) in bars.iter().enumerate() {
            // plotters counts y upwards: bar k spans [n - 1 - k, n - k], so the first is on top.
            let (bottom, middle, top) = (n - 1.0 - k as f64, n - 0.5 - k as f64, n - k as f64);
            let (x, y) = chart.backend_coord(&(0.0, middle));
            canvas.draw(&Text::new(label.as_str(), (x - 8, y), label_style.clone()))?;
            let Some(r) = result else { continue };
            let mut left = 0.0;
            for (fraction, colour) in [(r.success, SUCCESS), (r.timeout, TIMEOUT), (r.crash, CRASH)] {
                let mut bar = Rectangle::new([(left, bottom), (left + fraction, top)], colour.filled());
                bar.set_margin(3, 3, 0, 0);
                chart.plotting_area().draw(&bar)?;
                // Percentages on the segments wide enough to hold them.
                if fraction >= 0.06 {
                    let text = format!("{:.0}%", 100.0 * fraction);
                    let at = (left + fraction / 2.0, middle);
                    chart.plotting_area().draw(&Text::new(text, at, centred.clone()))?;
                }
                left += fraction;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "iteration,episodes,steps,success_rate,crash_rate,episode_length,return,\
        discounted_return,discounted_cost,kl,entropy,cpo_case,line_search_fraction,\
        value_explained_variance,wall_time_s,steps_per_s";

    /// A metrics row with every column, as the trainer writes them.
    fn row(iteration: u64, success: f64, crash: f64) -> String {
        format!("{iteration},10,5000,{success},{crash},250,1.5,0.9,0.1,0.01,1.2,1,0.5,0.8,12.5,400")
    }

    fn metrics(rows: &[String]) -> String {
        format!("{HEADER}\n{}\n", rows.join("\n"))
    }

    #[test]
    fn no_two_run_colours_are_alike() {
        // `trainer reproduction` plots seven RL runs (results/reproduction/): with the former
        // six-colour cycle two of them were drawn alike.
        for (i, a) in RUNS.iter().enumerate() {
            assert!(RUNS[i + 1..].iter().all(|b| b != a), "colour {i} repeats");
        }
    }

    #[test]
    fn rolling_mean_matches_a_hand_computed_reference() {
        let values = [1.0, 2.0, 3.0, 4.0, 5.0, 9.0];
        // Window 3: [1], [1,2], [1,2,3], [2,3,4], [3,4,5], [4,5,9].
        let expected = [1.0, 1.5, 2.0, 3.0, 4.0, 6.0];
        assert_eq!(rolling_mean(&values, 3), expected);
        assert_eq!(rolling_mean(&values, 1), values);
        assert_eq!(rolling_mean(&values, 0), values);
        assert_eq!(rolling_mean(&values, 100), [1.0, 1.5, 2.0, 2.5, 3.0, 4.0]);
        assert!(rolling_mean(&[], 20).is_empty());
    }

    #[test]
    fn parses_a_good_file_by_column_name() {
        let path = Path::new("run/metrics.csv");
        let text = metrics(&[row(0, 0.0, 1.0), row(1, 0.25, 0.5), String::new()]);
        let rows = parse_metrics(&text, path).unwrap();
        assert_eq!(
            rows,
            [
                MetricsRow { iteration: 0, success_rate: 0.0, crash_rate: 1.0 },
                MetricsRow { iteration: 1, success_rate: 0.25, crash_rate: 0.5 }
            ]
        );
        // Reordered columns: found by name, not position.
        let rows = parse_metrics("crash_rate,iteration,success_rate\r\n0.5,7,0.25\r\n", path).unwrap();
        assert_eq!(rows, [MetricsRow { iteration: 7, success_rate: 0.25, crash_rate: 0.5 }]);
    }

    #[test]
    fn typed_errors_name_file_line_and_column() {
        let path = Path::new("run/metrics.csv");
        let text = metrics(&[row(0, 0.0, 1.0)]).replace("crash_rate", "crashes");
        let e = parse_metrics(&text, path).unwrap_err();
        assert!(matches!(e, MetricsError::MissingColumn { column: "crash_rate", .. }), "{e:?}");
        assert_eq!(e.to_string(), "run/metrics.csv:1: no column `crash_rate` in the header");

        let text = metrics(&[row(0, 0.0, 1.0), row(1, 0.5, 0.5).replace(",0.5,0.5,", ",0.5,n/a,")]);
        let e = parse_metrics(&text, path).unwrap_err();
        let expected =
            MetricsError::BadValue { path: path.into(), line: 3, column: "crash_rate", value: "n/a".into() };
        assert_eq!(e.to_string(), expected.to_string());
        assert!(matches!(e, MetricsError::BadValue { line: 3, column: "crash_rate", .. }));

        let e = parse_metrics(&format!("{HEADER}\n1,2,3\n"), path).unwrap_err();
        assert!(matches!(e, MetricsError::FieldCount { line: 2, expected: 16, found: 3, .. }), "{e:?}");
    }

    /// Decodes a PNG: its size and whether it holds more than one colour.
    fn decode(path: &Path) -> ((u32, u32), bool) {
        let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut pixels).unwrap();
        let pixels = &pixels[..info.buffer_size()];
        let channels = info.color_type.samples();
        let first = &pixels[..channels];
        ((info.width, info.height), pixels.chunks(channels).any(|p| p != first))
    }

    fn scratch(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("trainer-plot-{}-{name}", std::process::id()))
    }

    #[test]
    fn curves_write_a_png() {
        let run = |phase: f64| {
            let rows =
                (0..60).map(|i| row(i, (i as f64 / 60.0 + phase).min(1.0), 0.3 * (1.0 - i as f64 / 60.0)));
            parse_metrics(&metrics(&rows.collect::<Vec<_>>()), Path::new("m.csv")).unwrap()
        };
        let out = scratch("curves.png");
        let scores = (0..6)
            .map(|k| Score {
                iteration: 10 * k,
                episodes: 120,
                success: 0.1 * k as f64,
                timeout: 0.0,
                crash: 0.0,
            })
            .collect();
        let runs = [
            Curve { label: "il+rl".into(), metrics: run(0.2), mean_action: scores },
            Curve::training("rl".into(), run(0.0)),
        ];
        curves(&runs, DEFAULT_WINDOW, &out).unwrap();
        assert_eq!(decode(&out), (SIZE, true));
        std::fs::remove_file(&out).unwrap();
    }

    #[test]
    fn eval_bars_write_a_png() {
        let report = |success: f64, crash: f64| {
            let r = format!(
                r#"{{"episodes": 100, "success": {success}, "timeout": {}, "crash": {crash}, "lambda_d": 1.1, "lambda_t": null}}"#,
                1.0 - success - crash
            );
            let json = format!(r#"{{"overall": {r}, "maps": {{"maze": {r}, "clutter": {r}}}}}"#);
            serde_json::from_str::<Report>(&json).unwrap()
        };
        let out = scratch("eval.png");
        eval_bars(&[("il".into(), report(0.6, 0.3)), ("il+rl".into(), report(0.9, 0.05))], &out).unwrap();
        assert_eq!(decode(&out), (SIZE, true));
        std::fs::remove_file(&out).unwrap();
    }

    #[test]
    fn reads_a_report_trainer_eval_wrote() {
        // A file `trainer eval --json` wrote for the paper recipe's int8 export
        // (weights/MANIFEST.md), with the numbers docs/learning.md quotes from it.
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../results/c1000+CPO/eval-int8.json");
        let file: Report = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
        assert_eq!((file.overall.episodes, file.overall.success, file.overall.crash), (200, 0.87, 0.04));
        assert_eq!((file.maps["maze"].success, file.maps["clutter"].success), (0.8, 0.94));
        let out = scratch("recorded.png");
        eval_bars(&[("c1000+CPO".into(), file)], &out).unwrap();
        assert_eq!(decode(&out), (SIZE, true));
        std::fs::remove_file(&out).unwrap();
    }
}
