//! Maps: map_server loading semantics and errors on small hand-made files, the built-in maps,
//! the generated families, episode files and rendering. Expected values are worked out by hand
//! in the comments, never taken from the code under test.

use navsim::maps::connectivity::free_space;
use navsim::maps::episodes::{EpisodeTrace, TraceError, read_traces, to_json_lines};
use navsim::maps::generate::{Family, generate};
use navsim::maps::render::{self, render};
use navsim::maps::save::map_files;
use navsim::maps::{Map, MapError, builtin, load_map_yaml, resolve_map};
use navsim::sim::env::Outcome;
use navsim::sim::{Cell, Grid};
use std::path::{Path, PathBuf};

use Cell::{Free as F, Occupied as O, Unknown as U};

/// A fresh, empty folder for one test.
fn temp_dir(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("maps-tests").join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The standard YAML of a test map, with `extra` lines appended.
fn yaml(image: &str, extra: &str) -> String {
    format!(
        "image: {image}\nresolution: 0.5\norigin: [1.0, -2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n\
         free_thresh: 0.196\n{extra}"
    )
}

/// Writes `map.yaml` (from `yaml_text`) and the image `image_name` into a fresh folder and loads
/// the map.
fn load(test: &str, yaml_text: &str, image_name: &str, image: &[u8]) -> Result<Map, MapError> {
    let dir = temp_dir(test);
    std::fs::write(dir.join(image_name), image).unwrap();
    std::fs::write(dir.join("map.yaml"), yaml_text).unwrap();
    load_map_yaml(&dir.join("map.yaml"))
}

fn png_bytes(width: u32, height: u32, colour: png::ColorType, depth: png::BitDepth, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(colour);
    encoder.set_depth(depth);
    if colour == png::ColorType::Indexed {
        encoder.set_palette(vec![0, 0, 0, 255, 255, 255]);
    }
    let mut writer = encoder.write_header().unwrap();
    writer.write_image_data(data).unwrap();
    writer.finish().unwrap();
    out
}

/// The cells of a grid, top row first (as the image was written), for comparing with images.
fn rows_top_first(grid: &Grid) -> Vec<Vec<Cell>> {
    (0..grid.height()).rev().map(|j| (0..grid.width()).map(|i| grid.cell(i, j).unwrap()).collect()).collect()
}

/// A 3x2 image whose top-left pixel is black and the rest white, in every format.
const CORNER_P2: &str = "P2\n# one black pixel, top left\n3 2\n255\n0 255 255\n255 255 255\n";

#[test]
fn the_top_left_pixel_lands_in_the_top_left_cell_with_origin_and_resolution() {
    let map = load("corner-p2", &yaml("m.pgm", ""), "m.pgm", CORNER_P2.as_bytes()).unwrap();
    let grid = &map.grid;
    assert_eq!(map.name, "map");
    assert_eq!((grid.width(), grid.height(), grid.resolution(), grid.origin()), (3, 2, 0.5, [1.0, -2.0]));
    // 3 x 0.5 m wide, 2 x 0.5 m high from (1, -2).
    assert_eq!(grid.bounds(), [1.0, -2.0, 2.5, -1.0]);
    // Image row 0 is the grid's top row (j = 1).
    assert_eq!(grid.cell(0, 1), Some(O));
    assert_eq!(rows_top_first(grid), [[O, F, F], [F, F, F]]);
    // The point (1.2, -1.2) lies in the top-left cell; its occupancy value is 100.
    assert_eq!(grid.cell_of(1.2, -1.2), (0, 1));
    assert_eq!(map.occupancy, [0, 0, 0, 100, 0, 0]);
}

#[test]
fn p5_at_8_and_16_bits_and_png_grey_read_like_p2() {
    let expected = [[O, F, F], [F, F, F]];
    let mut p5 = b"P5 # comment in the header\n3 2\n# another\n255\n".to_vec();
    p5.extend([0, 255, 255, 255, 255, 255]);
    // maxval 1000, big-endian 16-bit samples: 0 and 1000.
    let mut p5_16 = b"P5\n3 2\n1000\n".to_vec();
    for v in [0u16, 1000, 1000, 1000, 1000, 1000] {
        p5_16.extend(v.to_be_bytes());
    }
    let grey =
        png_bytes(3, 2, png::ColorType::Grayscale, png::BitDepth::Eight, &[0, 255, 255, 255, 255, 255]);
    // 1-bit grey: rows packed MSB first, padded to a byte: 011..... and 111.....
    let grey1 = png_bytes(3, 2, png::ColorType::Grayscale, png::BitDepth::One, &[0b0110_0000, 0b1110_0000]);
    // 16-bit grey PNG, big-endian.
    let grey16 = png_bytes(
        3,
        2,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &[0, 0, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255],
    );
    for (name, bytes) in
        [("p5.pgm", p5), ("p5-16.pgm", p5_16), ("g.png", grey), ("g1.png", grey1), ("g16.png", grey16)]
    {
        let map = load(name, &yaml(name, ""), name, &bytes).unwrap();
        assert_eq!(rows_top_first(&map.grid), expected, "{name}");
    }
}

#[test]
fn sixteen_bit_pgm_values_are_rescaled_with_rounding() {
    // maxval 1000: 500 -> (500 * 255 + 500) / 1000 = 128 (127.5 rounded up), p = 127 / 255
    // = 0.498: between the thresholds, unknown. 740 -> 189 (188.7), p = 0.259: unknown.
    // 804 -> 205 (205.02), p = 0.196078 > 0.196: unknown; 806 -> 206 (205.53), p = 0.192:
    // free. 350 -> 89 (89.25), p = 0.651 > 0.65: occupied; 352 -> 90 (89.76), p = 0.647:
    // unknown.
    let mut p5 = b"P5\n6 1\n1000\n".to_vec();
    for v in [500u16, 740, 804, 806, 350, 352] {
        p5.extend(v.to_be_bytes());
    }
    let map = load("p5-round", &yaml("m.pgm", ""), "m.pgm", &p5).unwrap();
    assert_eq!(map.occupancy, [-1, -1, -1, 0, 100, -1]);
}

/// A one-row P2 image of the given grey levels.
fn row_p2(values: &[u16], maxval: u16) -> String {
    let row: Vec<String> = values.iter().map(u16::to_string).collect();
    format!("P2\n{} 1\n{maxval}\n{}\n", values.len(), row.join(" "))
}

#[test]
fn trinary_thresholds_are_strict_as_in_map_server() {
    // occupied_thresh 0.6, free_thresh 0.2. p = (255 - v) / 255:
    // v = 0: p = 1, occupied; 101: p = 0.604, occupied; 102: p = 153/255 = 0.6 exactly, not
    // above: unknown; 203: p = 0.2039, unknown; 204: p = 51/255 = 0.2 exactly, not below:
    // unknown; 205: p = 0.196, free; 255: p = 0, free.
    let text = "image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.6\n\
                free_thresh: 0.2\nmode: trinary\n";
    let image = row_p2(&[0, 101, 102, 203, 204, 205, 255], 255);
    let map = load("trinary", text, "m.pgm", image.as_bytes()).unwrap();
    assert_eq!(map.occupancy, [100, 100, -1, -1, -1, 0, 0]);
    assert_eq!(rows_top_first(&map.grid), [[O, O, U, U, U, F, F]]);
    // negate: p = v / 255: 0 -> free, 101 -> 0.396 unknown, 204 -> 0.8 occupied.
    let negated = text.replace("negate: 0", "negate: 1");
    let map = load("trinary-negate", &negated, "m.pgm", row_p2(&[0, 101, 204], 255).as_bytes()).unwrap();
    assert_eq!(map.occupancy, [0, -1, 100]);
}

#[test]
fn scale_mode_grades_the_values_between_the_thresholds() {
    // free 0.2, occupied 0.6: v = 153 gives p = 0.4, 99 * (0.4 - 0.2) / 0.4 = 49.5 -> 49;
    // v = 178: p = 77/255 = 0.30196, 99 * 0.10196 / 0.4 = 25.24 -> 25. v = 0 and 255 stay
    // occupied and free. Graded values are unknown cells.
    let text = "image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.6\n\
                free_thresh: 0.2\nmode: scale\n";
    let map = load("scale", text, "m.pgm", row_p2(&[0, 153, 178, 255], 255).as_bytes()).unwrap();
    assert_eq!(map.occupancy, [100, 49, 25, 0]);
    assert_eq!(rows_top_first(&map.grid), [[O, U, U, F]]);
}

#[test]
fn raw_mode_uses_the_grey_level_itself() {
    // 0 free, 100 occupied, 255 = -1 unknown, 50 a probability (unknown cell), 200 not an
    // occupancy value (unknown cell). With negate, 255 - v: 255 -> 0 free, 155 -> 100.
    let text = yaml("m.pgm", "mode: raw\n");
    let map = load("raw", &text, "m.pgm", row_p2(&[0, 100, 255, 50, 200], 255).as_bytes()).unwrap();
    assert_eq!(map.occupancy, [0, 100, -1, 50, 200u8 as i8]);
    assert_eq!(rows_top_first(&map.grid), [[F, O, U, U, U]]);
    let negated = text.replace("negate: 0", "negate: 1");
    let map = load("raw-negate", &negated, "m.pgm", row_p2(&[255, 155], 255).as_bytes()).unwrap();
    assert_eq!(map.occupancy, [0, 100]);
}

#[test]
fn colour_channels_are_averaged_and_alpha_follows_map_server() {
    // RGB: (255, 0, 0) averages 85, p = 0.667 > 0.65: occupied; (255, 255, 0) 170, p = 0.333:
    // unknown; (200, 220, 240) 220, p = 0.137: free.
    let rgb =
        png_bytes(3, 1, png::ColorType::Rgb, png::BitDepth::Eight, &[255, 0, 0, 255, 255, 0, 200, 220, 240]);
    let map = load("rgb", &yaml("m.png", ""), "m.png", &rgb).unwrap();
    assert_eq!(map.occupancy, [100, -1, 0]);
    // RGBA, trinary: alpha is averaged in. (0,0,0,255) -> 63.75, p = 0.75: occupied;
    // (255,255,255,255) free; (255,255,255,0) -> 191.25, p = 0.25: unknown; (0,0,0,0) -> 0:
    // occupied; (128,128,128,0) -> 96, p = 0.624: unknown.
    let pixels = [0, 0, 0, 255, 255, 255, 255, 255, 255, 255, 255, 0, 0, 0, 0, 0, 128, 128, 128, 0];
    let rgba = png_bytes(5, 1, png::ColorType::Rgba, png::BitDepth::Eight, &pixels);
    let map = load("rgba-trinary", &yaml("m.png", ""), "m.png", &rgba).unwrap();
    assert_eq!(map.occupancy, [100, 0, -1, 100, -1]);
    // RGBA, scale: colour only. (255,255,255,0): p = 0, free even though transparent;
    // (0,0,0,0): occupied; (128,128,128,0): p = 0.498, between the thresholds and transparent:
    // unknown; (128,128,128,255) opaque: 99 * (0.498 - 0.196) / 0.454 = 65.86 -> 65.
    let pixels = [255, 255, 255, 0, 0, 0, 0, 0, 128, 128, 128, 0, 128, 128, 128, 255];
    let rgba = png_bytes(4, 1, png::ColorType::Rgba, png::BitDepth::Eight, &pixels);
    let map = load("rgba-scale", &yaml("m.png", "mode: scale\n"), "m.png", &rgba).unwrap();
    assert_eq!(map.occupancy, [0, 100, -1, 65]);
    // Grey + alpha becomes RGBA (g, g, g, a), as SDL_image loads it: (0, 255) -> 63.75,
    // occupied; (255, 0) -> 191.25, unknown; (255, 255) free.
    let la =
        png_bytes(3, 1, png::ColorType::GrayscaleAlpha, png::BitDepth::Eight, &[0, 255, 255, 0, 255, 255]);
    let map = load("grey-alpha", &yaml("m.png", ""), "m.png", &la).unwrap();
    assert_eq!(map.occupancy, [100, -1, 0]);
}

#[test]
fn the_image_path_is_relative_to_the_yaml_folder_or_absolute() {
    let dir = temp_dir("image-path");
    std::fs::create_dir(dir.join("img")).unwrap();
    std::fs::write(dir.join("img").join("m.pgm"), CORNER_P2).unwrap();
    std::fs::write(dir.join("rel.yaml"), yaml("img/m.pgm", "")).unwrap();
    let absolute = dir.join("img").join("m.pgm");
    std::fs::write(dir.join("abs.yaml"), yaml(&format!("\"{}\"", absolute.display()), "")).unwrap();
    for file in ["rel.yaml", "abs.yaml"] {
        // Load through resolve_map, as the command line does, from a different working folder.
        let map = resolve_map(dir.join(file).to_str().unwrap()).unwrap();
        assert_eq!(rows_top_first(&map.grid), [[O, F, F], [F, F, F]], "{file}");
    }
}

/// Loads a map whose YAML is `text` and whose image is the corner P2 image, expecting an error.
fn load_error(test: &str, text: &str) -> (MapError, String) {
    let error = load(test, text, "m.pgm", CORNER_P2.as_bytes()).unwrap_err();
    let message = error.to_string();
    (error, message)
}

#[test]
fn every_yaml_error_names_the_file_and_the_field_or_line() {
    let good = yaml("m.pgm", "");
    // Missing fields.
    for field in ["image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"] {
        let text: String = good.lines().filter(|l| !l.starts_with(field)).map(|l| format!("{l}\n")).collect();
        let (error, message) = load_error(&format!("missing-{field}"), &text);
        assert!(matches!(error, MapError::MissingField { field: f, .. } if f == field), "{error:?}");
        assert!(message.contains("map.yaml") && message.contains(field), "{message}");
    }
    // Wrong types: (replaced line, field, line number).
    let wrong_types = [
        ("resolution: 0.5", "resolution: fine", "resolution", 2),
        ("resolution: 0.5", "resolution: [0.5]", "resolution", 2),
        ("origin: [1.0, -2.0, 0.0]", "origin: 5", "origin", 3),
        ("origin: [1.0, -2.0, 0.0]", "origin: [1.0, -2.0]", "origin", 3),
        ("origin: [1.0, -2.0, 0.0]", "origin: [1.0, x, 0.0]", "origin", 3),
        ("negate: 0", "negate: yes", "negate", 4),
        ("negate: 0", "negate: 0.5", "negate", 4),
        ("occupied_thresh: 0.65", "occupied_thresh: high", "occupied_thresh", 5),
        ("image: m.pgm", "image: [m.pgm]", "image", 1),
    ];
    for (from, to, field, line) in wrong_types {
        let (error, message) = load_error(&format!("type-{field}"), &good.replace(from, to));
        assert!(
            matches!(&error, MapError::FieldType { field: f, line: l, .. } if *f == field && *l == line),
            "{to}: {error:?}"
        );
        assert!(message.contains(&format!("map.yaml:{line}")) && message.contains(field), "{message}");
    }
    // Out-of-range values.
    let out_of_range = [
        ("resolution: 0.5", "resolution: 0", "resolution", 2),
        ("resolution: 0.5", "resolution: -0.05", "resolution", 2),
        ("resolution: 0.5", "resolution: 1e999", "resolution", 2),
        ("origin: [1.0, -2.0, 0.0]", "origin: [1.0, -2.0, 0.5]", "origin", 3),
        ("negate: 0", "negate: 2", "negate", 4),
        ("occupied_thresh: 0.65", "occupied_thresh: 1.5", "occupied_thresh", 5),
        ("free_thresh: 0.196", "free_thresh: -0.1", "free_thresh", 6),
        ("free_thresh: 0.196", "free_thresh: 0.65", "free_thresh", 6),
        ("free_thresh: 0.196", "free_thresh: 0.7", "free_thresh", 6),
    ];
    for (from, to, field, line) in out_of_range {
        let (error, message) = load_error(&format!("range-{field}"), &good.replace(from, to));
        assert!(
            matches!(&error, MapError::FieldValue { field: f, line: l, .. } if *f == field && *l == line),
            "{to}: {error:?}"
        );
        assert!(message.contains(&format!("map.yaml:{line}")) && message.contains(field), "{message}");
    }
    let (error, message) = load_error("mode", &yaml("m.pgm", "mode: Trinary\n"));
    assert!(matches!(error, MapError::FieldValue { field: "mode", line: 7, .. }), "{error:?}");
    assert!(message.contains("Trinary"), "{message}");
    let (error, _) = load_error("yaw", &good.replace("0.0]", "0.5]"));
    assert!(error.to_string().contains("rotated maps are not supported"), "{error}");
    // Syntax.
    let (error, message) = load_error("syntax", &good.replace("negate: 0", "negate 0"));
    assert!(matches!(error, MapError::Syntax { line: 4, .. }), "{error:?}");
    assert!(message.contains("map.yaml:4"), "{message}");
    let (error, _) = load_error("repeated", &format!("{good}resolution: 1\n"));
    assert!(matches!(error, MapError::Syntax { line: 7, .. }), "{error:?}");
}

#[test]
fn image_errors_name_the_image_file() {
    let cases: [(&str, Vec<u8>, bool); 7] = [
        // (image bytes, unsupported rather than malformed)
        ("truncated.pgm", b"P5\n3 2\n255\n\x00\x01".to_vec(), false),
        ("above-maxval.pgm", b"P2\n2 1\n100\n50 101\n".to_vec(), false),
        ("short-p2.pgm", b"P2\n2 2\n255\n1 2 3\n".to_vec(), false),
        ("bad-png.png", b"\x89PNG\r\n\x1a\nnot really".to_vec(), false),
        ("colour.ppm", b"P6\n1 1\n255\n\x00\x00\x00".to_vec(), true),
        ("text.pgm", b"hello".to_vec(), true),
        ("indexed.png", png_bytes(2, 1, png::ColorType::Indexed, png::BitDepth::Eight, &[0, 1]), true),
    ];
    for (name, bytes, unsupported) in cases {
        let error = load(name, &yaml(name, ""), name, &bytes).unwrap_err();
        match (&error, unsupported) {
            (MapError::Image { path, .. }, false) | (MapError::UnsupportedImage { path, .. }, true) => {
                assert_eq!(path.file_name().unwrap(), name);
            }
            _ => panic!("{name}: {error:?}"),
        }
        assert!(error.to_string().contains(name), "{error}");
    }
    // A missing image.
    let dir = temp_dir("missing-image");
    std::fs::write(dir.join("map.yaml"), yaml("nowhere.pgm", "")).unwrap();
    let error = load_map_yaml(&dir.join("map.yaml")).unwrap_err();
    assert!(matches!(&error, MapError::Io { path, .. } if path.ends_with("nowhere.pgm")), "{error:?}");
    // A missing YAML file.
    let error = load_map_yaml(&dir.join("absent.yaml")).unwrap_err();
    assert!(matches!(&error, MapError::Io { path, .. } if path.ends_with("absent.yaml")), "{error:?}");
}

#[test]
fn resolve_map_takes_built_in_names_and_rejects_unknown_ones() {
    assert_eq!(resolve_map("tm1").unwrap().name, "tm1");
    let error = resolve_map("tm9").unwrap_err();
    assert!(matches!(&error, MapError::UnknownMap { name, .. } if name == "tm9"), "{error:?}");
    assert!(error.to_string().contains("tm123"), "lists the built-in names: {error}");
    assert!(matches!(resolve_map("no/such.yaml"), Err(MapError::Io { .. })));
}

#[test]
fn shipped_built_in_maps_are_byte_identical_to_their_generators() {
    for b in builtin::BUILTINS {
        let drawn = b.draw();
        assert!(
            map_files(&drawn, b.name) == b.shipped_files(),
            "maps/{}.yaml or .pgm differ from the code that draws them: run \
             `cargo run -p trainer -- maps build-builtin --out maps/` and review the change",
            b.name
        );
        // And the loader reads them back as drawn.
        assert_eq!(b.load().unwrap().grid, drawn.grid, "{}", b.name);
    }
}

#[test]
fn built_in_maps_have_the_documented_extents() {
    // (name, width and height in cells, origin); at 5 cm but for the Stage-placed seed
    // rooms, whose cell is 20/520 m (see `stage_floorplan`).
    let expected: [(&str, usize, usize, [f64; 2]); 12] = [
        ("tm1", 260, 260, [-10.0, 0.0]),
        ("tm2", 260, 260, [0.0, 0.0]),
        ("tm3", 260, 260, [0.0, -10.0]),
        ("tm123", 520, 520, [-10.0, -10.0]),
        ("tm1-npy", 200, 200, [-10.0, 0.0]),
        ("tm2-npy", 200, 200, [0.0, 0.0]),
        ("tm3-npy", 200, 200, [0.0, -10.0]),
        ("tm123-npy", 400, 400, [-10.0, -10.0]),
        ("simple", 200, 200, [-5.0, -5.0]),
        ("complex", 400, 280, [0.0, 0.0]),
        ("maze", 200, 200, [-5.0, -5.0]),
        ("clutter", 200, 200, [-5.0, -5.0]),
    ];
    let names: Vec<&str> = builtin::BUILTINS.iter().map(|b| b.name).collect();
    assert_eq!(names, expected.map(|e| e.0));
    for (name, width, height, origin) in expected {
        let grid = resolve_map(name).unwrap().grid;
        let resolution = if width % 260 == 0 { 20.0 / 520.0 } else { 0.05 };
        assert_eq!((grid.width(), grid.height(), grid.resolution()), (width, height, resolution));
        assert!(grid.origin().iter().zip(origin).all(|(a, b)| (a - b).abs() < 1e-9), "{name}");
    }
}

fn at(grid: &Grid, x: f64, y: f64) -> Cell {
    let (i, j) = grid.cell_of(x, y);
    grid.cell(i as usize, j as usize).unwrap()
}

#[test]
fn npy_seed_rooms_follow_the_seed_segment_list() {
    let tm1 = resolve_map("tm1-npy").unwrap().grid;
    // H (-10, 7)-(-8, 7), 0.1 m thick, ends extended by 0.05 m: y in [6.95, 7.05], x to -7.95.
    assert_eq!(at(&tm1, -9.0, 7.02), O);
    assert_eq!(at(&tm1, -9.0, 6.97), O);
    assert_eq!(at(&tm1, -9.0, 7.08), F);
    assert_eq!(at(&tm1, -7.97, 7.0), O);
    assert_eq!(at(&tm1, -7.92, 7.0), F);
    // Outer wall inside the world: x in [-10, -9.9]; the dividing wall x in [-0.05, 0.05].
    assert_eq!(at(&tm1, -9.93, 5.0), O);
    assert_eq!(at(&tm1, -9.88, 5.0), F);
    assert_eq!(at(&tm1, -0.03, 5.0), O);
    assert_eq!(at(&tm1, -0.07, 5.0), F);
    // V (-3, 0)-(-3, 2) meets the bottom wall; free above y = 2.05.
    assert_eq!(at(&tm1, -3.0, 1.0), O);
    assert_eq!(at(&tm1, -3.0, 2.1), F);
    let tm2 = resolve_map("tm2-npy").unwrap().grid;
    // Pillar (1.5, 7), a 0.115 m square: cells with centres within 0.0575: 1.475 and 1.525.
    assert_eq!(at(&tm2, 1.48, 7.02), O);
    assert_eq!(at(&tm2, 1.58, 7.0), F);
    assert_eq!(at(&tm2, 4.27, 5.0), O); // V (4.25, 4)-(4.25, 6)
    let tm3 = resolve_map("tm3-npy").unwrap().grid;
    assert_eq!(at(&tm3, 3.0, -9.0), O); // H (1.5, -9)-(4.5, -9)
    assert_eq!(at(&tm3, 7.02, -8.98), O); // pillar (7, -9)
    assert_eq!(at(&tm3, 3.5, -3.4), F); // the gap between V (3.5, -4.25)-(3.5, -3.75) and V (3.5, -3)-...
    let tm123 = resolve_map("tm123-npy").unwrap().grid;
    // The bottom-left room is empty inside its walls: x, y in [-9.9, -0.05].
    for j in 0..tm123.height() {
        for i in 0..tm123.width() {
            let [x, y] = tm123.centre_of(i as i64, j as i64);
            if (-9.9..-0.05).contains(&x) && (-9.9..-0.05).contains(&y) {
                assert_eq!(tm123.cell(i, j), Some(F), "({x}, {y})");
            }
        }
    }
    // Each room map is the matching quarter of the world.
    for (room, i0, j0) in [(&tm1, 0, 200), (&tm2, 200, 200), (&tm3, 200, 0)] {
        for j in 0..200 {
            for i in 0..200 {
                assert_eq!(room.cell(i, j), tm123.cell(i0 + i, j0 + j));
            }
        }
    }
}

#[test]
fn built_in_maps_are_connected_for_the_robot() {
    const ROBOT: f64 = 0.178;
    for b in builtin::BUILTINS {
        let grid = b.draw().grid;
        let space = free_space(&grid, ROBOT);
        let area = space.region_cells as f64 * grid.resolution().powi(2);
        if b.name.starts_with("tm123") {
            // Four closed rooms of about 75-90 m^2 each: no region can hold more than one.
            assert!(space.connected_fraction() < 0.3 && area > 60.0, "tm123");
            continue;
        }
        assert!(space.connected_fraction() > 0.999, "{}: {}", b.name, space.connected_fraction());
        assert!(area > 60.0, "{}: {area} m^2", b.name);
        // Gaps of ~0.7 m everywhere in the maps we designed (a disc of 0.33 m needs >= 0.66 m
        // plus up to a cell of rasterisation): the seed's own rooms have 0.65 m gaps.
        if !b.name.starts_with("tm") {
            let wide = free_space(&grid, 0.33);
            assert!(wide.connected_fraction() > 0.99, "{}: {}", b.name, wide.connected_fraction());
        }
    }
}

#[test]
fn generated_maps_are_deterministic_connected_and_named() {
    for family in [Family::Rooms, Family::Clutter, Family::Maze] {
        for seed in 0..25 {
            let map = generate(family, seed);
            assert_eq!(map.name, format!("{}-{seed}", family.name()));
            assert_eq!(generate(family, seed), map, "{} is not deterministic", map.name);
            let grid = &map.grid;
            assert_eq!((grid.width(), grid.height(), grid.origin()), (200, 200, [-5.0, -5.0]));
            let space = free_space(grid, 0.178);
            assert!(space.connected_fraction() > 0.999, "{}: {}", map.name, space.connected_fraction());
            assert!(space.region_cells as f64 * 0.0025 > 50.0, "{}: small free space", map.name);
            let wide = free_space(grid, 0.33);
            assert!(wide.connected_fraction() > 0.99, "{}: {}", map.name, wide.connected_fraction());
            let obstacles = grid.cells().iter().filter(|&&c| c == O).count();
            assert!(obstacles > 2000, "{}: only {obstacles} occupied cells", map.name);
        }
        assert_ne!(generate(family, 1).grid, generate(family, 2).grid);
    }
    assert_ne!(generate(Family::Rooms, 3).grid, generate(Family::Clutter, 3).grid);
}

/// FNV-1a, to fingerprint files.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

#[test]
fn generated_families_do_not_drift() {
    // An evaluation on "rooms seeds 0-99" must mean the same maps tomorrow. If a deliberate
    // change to a generator breaks this, update the fingerprints and say so in the commit.
    let fingerprints: Vec<u64> = [Family::Rooms, Family::Clutter, Family::Maze]
        .iter()
        .map(|&f| fnv1a(&map_files(&generate(f, 7), "x").pgm))
        .collect();
    assert_eq!(fingerprints, [4409463624278087609, 4567328774063484042, 2377067380474662242]);
}

fn trace() -> EpisodeTrace {
    EpisodeTrace {
        start: [1.5, 2.5, 0.0],
        target: [2.5, 2.7],
        path: vec![[1.5, 2.5], [2.0, 2.5], [2.0, 2.8]],
        outcome: Outcome::Crash,
        crashes: vec![[1.2, 2.2]],
    }
}

#[test]
fn episode_files_round_trip_and_bad_lines_are_named() {
    let dir = temp_dir("episodes");
    let path = dir.join("e.jsonl");
    let mut second = trace();
    second.outcome = Outcome::Success;
    second.crashes.clear();
    std::fs::write(&path, to_json_lines(&[trace(), second.clone()])).unwrap();
    assert_eq!(read_traces(&path).unwrap(), [trace(), second]);
    // Optional fields, extra keys, blank lines.
    let text = "{\"start\":[0,0,0],\"target\":[1,1],\"outcome\":\"timeout\",\"steps\":300}\n\n";
    std::fs::write(&path, text).unwrap();
    let traces = read_traces(&path).unwrap();
    assert_eq!((traces[0].outcome, traces[0].path.len(), traces[0].end()), (Outcome::Timeout, 0, [0.0, 0.0]));
    for (bad, line) in [
        (
            format!(
                "{}\n{{\"start\":[0,0,0],\"target\":[1,1],\"outcome\":\"crashed\"}}\n",
                to_json_lines(&[trace()])
            ),
            3,
        ),
        ("{\"start\":[0,0],\"target\":[1,1],\"outcome\":\"crash\"}\n".to_string(), 1),
        ("not json\n".to_string(), 1),
    ] {
        std::fs::write(&path, bad).unwrap();
        let error = read_traces(&path).unwrap_err();
        assert!(matches!(&error, TraceError::Line { line: l, .. } if *l == line), "{error:?}");
        assert!(error.to_string().contains(&format!("e.jsonl:{line}:")), "{error}");
        assert!(!error.to_string().contains("line 1 column"), "serde's own position is dropped: {error}");
    }
}

#[test]
fn render_draws_cells_and_markers_at_their_pixels() {
    // 20 x 10 cells of 0.1 m from (1, 2): x in [1, 3], y in [2, 3]. 10 pixels per cell, so
    // 200 x 100 pixels and 100 pixels per metre; pixel (u, v) = ((x - 1) * 100, (3 - y) * 100).
    let mut grid = Grid::free(20, 10, 0.1, [1.0, 2.0]);
    grid.set(0, 9, O); // top-left cell: pixels 0..10 x 0..10
    grid.set(19, 0, U); // bottom-right cell: pixels 190..200 x 90..100
    let image = render(&grid, &[trace()], 10);
    assert_eq!((image.width, image.height), (200, 100));
    assert_eq!(image.pixel(5, 5), render::OCCUPIED);
    assert_eq!(image.pixel(195, 95), render::UNKNOWN);
    assert_eq!(image.pixel(120, 80), render::FREE);
    // Start (1.5, 2.5) -> (50, 50); target (2.5, 2.7) -> (150, 30); end (2.0, 2.8) -> (100, 20).
    assert_eq!(image.pixel(50, 50), render::START);
    assert_eq!(image.pixel(150, 30), render::TARGET);
    assert_eq!(image.pixel(100, 20), render::END);
    // The path from (50, 50) to (100, 50), then up to (100, 20): its middle is (75, 50).
    assert_eq!(image.pixel(75, 50), render::PATH);
    assert_eq!(image.pixel(100, 35), render::PATH);
    assert_eq!(image.pixel(75, 56), render::FREE);
    // Crash (1.2, 2.2) -> (20, 80): the cross's centre and the ends of its arms.
    assert_eq!(image.pixel(20, 80), render::CRASH);
    assert_eq!(image.pixel(15, 75), render::CRASH);
    assert_eq!(image.pixel(25, 85), render::CRASH);
    assert_eq!(image.pixel(20, 75), render::FREE);
    // The PNG decodes to the same picture.
    let png = image.to_png().unwrap();
    let mut reader = png::Decoder::new(std::io::Cursor::new(&png)).read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    assert_eq!((info.width, info.height, info.color_type), (200, 100, png::ColorType::Rgb));
    assert_eq!(pixels, image.pixels.as_flattened());
    // A readable default: at least 800 pixels on the long side.
    assert_eq!(render::default_scale(&grid), 40);
    assert_eq!(render::default_scale(&resolve_map("complex").unwrap().grid), 2);
}
