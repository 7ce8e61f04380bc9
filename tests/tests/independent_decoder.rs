//! An independent decoder for the policy weights file, written from `weights/FORMAT.md` alone,
//! without reading `policy-core/src` and without the `postcard` crate.
//!
//! It decodes the shipped example files and checks them against what `policy-core` reports,
//! runs an f64 reference of the F32 network (and of the observation pipeline) against the f32
//! runtime, re-implements the Int8 integer pipeline and requires the runtime to match it bit
//! for bit, and checks that a corrupted body fails the CRC.

const F32_FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../weights/example-random-f32.postcard");
const INT8_FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../weights/example-random-int8.postcard");
/// Version 3 files of the architecture that reads its previous command (40 inputs, 64-32).
const COMMAND_F32_FILE: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../weights/example-random-command-f32.postcard");
const COMMAND_INT8_FILE: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../weights/example-random-command-int8.postcard");
const V1_INT8_FILE: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../policy-core/tests/data/v1-he-8-4-int8.postcard");

/// Samples used by the forward-pass comparisons.
const SAMPLES: usize = 300;

// ---------------------------------------------------------------------------------------------
// The decoder (FORMAT.md §1-§3, §5).
// ---------------------------------------------------------------------------------------------

/// FORMAT.md §1: the ASCII bytes `RIPW`.
const MAGIC: [u8; 4] = *b"RIPW";
/// FORMAT.md §1: the versions this decoder knows (1 and 2 differ in §4's hidden tanh scale, 3
/// adds §3's `observation.previous_command`).
const VERSIONS: std::ops::RangeInclusive<u64> = 1..=3;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Numeric {
    F32,
    Int8,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Activation {
    Tanh,
    Relu,
}

#[derive(Clone, Debug, PartialEq)]
struct ObservationConfig {
    scan_beams: u16,
    scan_fov_deg: u16,
    pooled_fov_deg: u16,
    sectors: u16,
    range_max: f32,
    target_cap: f32,
    /// Version 3: `[(lo, hi) of v, (lo, hi) of omega]` of the previous command, if read.
    previous_command: Option<[(f32, f32); 2]>,
}

#[derive(Clone, Debug, PartialEq)]
struct Provenance {
    model: String,
    recipe: String,
    iterations: u32,
    seed: u64,
    git_commit: String,
}

/// The arrays of one layer, already interpreted according to the numeric kind.
#[derive(Clone, Debug)]
enum LayerData {
    F32 {
        /// `outputs × inputs`, row-major.
        weights: Vec<f32>,
        bias: Vec<f32>,
    },
    Int8 {
        /// `outputs × inputs`, row-major.
        weights: Vec<i8>,
        bias: Vec<i32>,
        weight_scales: Vec<f32>,
        /// `(multiplier, shift)` per output channel.
        requant: Vec<(i32, i32)>,
    },
}

#[derive(Clone, Debug)]
struct Layer {
    inputs: usize,
    outputs: usize,
    data: LayerData,
    output_scale: f32,
}

#[derive(Clone, Debug)]
struct Model {
    version: u64,
    numeric: Numeric,
    layer_sizes: Vec<u16>,
    hidden_activation: Activation,
    observation: ObservationConfig,
    /// `[(lo, hi) of v, (lo, hi) of omega]`.
    actions: [(f32, f32); 2],
    input_scale: f32,
    provenance: Provenance,
    layers: Vec<Layer>,
}

#[derive(Clone, Debug, PartialEq)]
enum DecodeError {
    Truncated,
    BadMagic,
    UnsupportedVersion(u64),
    TrailingBytes(usize),
    ChecksumMismatch { stored: u32, computed: u32 },
    Malformed(String),
    Header(String),
    InconsistentSize { layer: usize, field: &'static str, expected: usize, found: usize },
    InvalidQuantisation { layer: usize, channel: usize },
}

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Truncated => write!(f, "the file is truncated"),
            Self::BadMagic => write!(f, "bad magic"),
            Self::UnsupportedVersion(v) => write!(f, "unsupported version {v}"),
            Self::TrailingBytes(n) => write!(f, "{n} trailing bytes"),
            Self::ChecksumMismatch { stored, computed } => {
                write!(f, "CRC mismatch: stored {stored:#010x}, computed {computed:#010x}")
            }
            Self::Malformed(why) => write!(f, "malformed body: {why}"),
            Self::Header(why) => write!(f, "inconsistent header: {why}"),
            Self::InconsistentSize { layer, field, expected, found } => {
                write!(f, "layer {layer}: {field} has {found} bytes, expected {expected}")
            }
            Self::InvalidQuantisation { layer, channel } => {
                write!(f, "layer {layer}, channel {channel}: invalid quantisation")
            }
        }
    }
}

/// CRC-32/ISO-HDLC, computed bit by bit (reflected polynomial 0xEDB88320).
fn crc32(data: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &byte in data {
        crc ^= u32::from(byte);
        for _ in 0..8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    crc ^ 0xFFFF_FFFF
}

/// Why a varint could not be read.
#[derive(Debug)]
enum VarintError {
    /// The input ended inside it.
    Eof,
    /// Continuation bit on the last allowed byte, or a value too large for its type.
    Invalid,
}

/// Unsigned LEB128 of at most `max_bytes` bytes whose value must not exceed `max_value`.
fn read_varint(bytes: &[u8], pos: &mut usize, max_bytes: usize, max_value: u64) -> Result<u64, VarintError> {
    let mut value: u128 = 0;
    for i in 0..max_bytes {
        let &byte = bytes.get(*pos).ok_or(VarintError::Eof)?;
        *pos += 1;
        value |= u128::from(byte & 0x7F) << (7 * i);
        if byte & 0x80 == 0 {
            return if value <= u128::from(max_value) { Ok(value as u64) } else { Err(VarintError::Invalid) };
        }
    }
    Err(VarintError::Invalid)
}

/// A cursor over the body. Running out of body bytes is a `Malformed` body: the CRC was
/// correct, so the writer declared too short a body.
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn err(&self, what: &str, why: &str) -> DecodeError {
        DecodeError::Malformed(format!("{what}: {why} at body offset {}", self.pos))
    }

    fn varint(&mut self, what: &str, max_bytes: usize, max_value: u64) -> Result<u64, DecodeError> {
        let start = self.pos;
        read_varint(self.bytes, &mut self.pos, max_bytes, max_value).map_err(|e| {
            self.pos = start;
            self.err(what, &format!("bad varint ({e:?})"))
        })
    }

    fn u16(&mut self, what: &str) -> Result<u16, DecodeError> {
        Ok(self.varint(what, 3, u64::from(u16::MAX))? as u16)
    }

    fn u32(&mut self, what: &str) -> Result<u32, DecodeError> {
        Ok(self.varint(what, 5, u64::from(u32::MAX))? as u32)
    }

    fn u64(&mut self, what: &str) -> Result<u64, DecodeError> {
        self.varint(what, 10, u64::MAX)
    }

    /// A sequence or byte-string length: a usize varint, below 2^32 here.
    fn len(&mut self, what: &str) -> Result<usize, DecodeError> {
        Ok(self.varint(what, 5, u64::from(u32::MAX))? as usize)
    }

    /// A unit-variant enum: its index as a varint u32.
    fn variant(&mut self, what: &str, count: u32) -> Result<u32, DecodeError> {
        let start = self.pos;
        let index = self.u32(what)?;
        if index >= count {
            self.pos = start;
            return Err(self.err(what, &format!("unknown enum index {index}")));
        }
        Ok(index)
    }

    fn take(&mut self, what: &str, n: usize) -> Result<&'a [u8], DecodeError> {
        let end = self.pos.checked_add(n).filter(|&end| end <= self.bytes.len());
        let Some(end) = end else { return Err(self.err(what, &format!("{n} bytes overrun the body"))) };
        let slice = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(slice)
    }

    fn f32(&mut self, what: &str) -> Result<f32, DecodeError> {
        let b = self.take(what, 4)?;
        Ok(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn bytes(&mut self, what: &str) -> Result<&'a [u8], DecodeError> {
        let n = self.len(what)?;
        self.take(what, n)
    }

    fn str(&mut self, what: &str) -> Result<String, DecodeError> {
        let start = self.pos;
        let raw = self.bytes(what)?;
        match std::str::from_utf8(raw) {
            Ok(s) => Ok(s.to_owned()),
            Err(e) => {
                self.pos = start;
                Err(self.err(what, &format!("invalid UTF-8 ({e})")))
            }
        }
    }
}

/// The raw, still uninterpreted fields of one `LayerRecord`.
struct RawLayer<'a> {
    weights: &'a [u8],
    bias: &'a [u8],
    weight_scales: &'a [u8],
    requant: &'a [u8],
    output_scale: f32,
}

fn le_f32s(bytes: &[u8]) -> Vec<f32> {
    bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

fn le_i32s(bytes: &[u8]) -> Vec<i32> {
    bytes.chunks_exact(4).map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

/// Decodes a whole weights file, checking in the order of FORMAT.md §1.
fn decode(file: &[u8]) -> Result<Model, DecodeError> {
    // 1. Magic.
    if file.len() < 4 {
        return Err(DecodeError::Truncated);
    }
    if file[..4] != MAGIC {
        return Err(DecodeError::BadMagic);
    }
    let mut pos = 4;
    // 2. Version, a varint u16.
    let version = read_varint(file, &mut pos, 3, u64::from(u16::MAX)).map_err(|e| match e {
        VarintError::Eof => DecodeError::Truncated,
        VarintError::Invalid => DecodeError::Malformed("version varint".into()),
    })?;
    if !VERSIONS.contains(&version) {
        return Err(DecodeError::UnsupportedVersion(version));
    }
    // 3. Body length, a varint u32, then L body bytes and 4 CRC bytes.
    let body_len = read_varint(file, &mut pos, 5, u64::from(u32::MAX)).map_err(|e| match e {
        VarintError::Eof => DecodeError::Truncated,
        VarintError::Invalid => DecodeError::Malformed("body length varint".into()),
    })? as usize;
    let body_end = pos + body_len;
    let crc_end = body_end + 4;
    if file.len() < crc_end {
        return Err(DecodeError::Truncated);
    }
    // 4. Nothing after the CRC.
    if file.len() > crc_end {
        return Err(DecodeError::TrailingBytes(file.len() - crc_end));
    }
    // 5. The CRC of everything before it.
    let c = &file[body_end..crc_end];
    let stored = u32::from_le_bytes([c[0], c[1], c[2], c[3]]);
    let computed = crc32(&file[..body_end]);
    if stored != computed {
        return Err(DecodeError::ChecksumMismatch { stored, computed });
    }
    // 6. The body.
    let mut r = Reader { bytes: &file[pos..body_end], pos: 0 };

    let numeric = match r.variant("numeric", 2)? {
        0 => Numeric::F32,
        _ => Numeric::Int8,
    };
    let n_sizes = r.len("layer_sizes length")?;
    if n_sizes > r.bytes.len() - r.pos {
        return Err(r.err("layer_sizes", "more entries than body bytes"));
    }
    let layer_sizes = (0..n_sizes).map(|_| r.u16("layer_sizes entry")).collect::<Result<Vec<_>, _>>()?;
    let hidden_activation = match r.variant("hidden_activation", 2)? {
        0 => Activation::Tanh,
        _ => Activation::Relu,
    };
    let observation = ObservationConfig {
        scan_beams: r.u16("observation.scan_beams")?,
        scan_fov_deg: r.u16("observation.scan_fov_deg")?,
        pooled_fov_deg: r.u16("observation.pooled_fov_deg")?,
        sectors: r.u16("observation.sectors")?,
        range_max: r.f32("observation.range_max")?,
        target_cap: r.f32("observation.target_cap")?,
        previous_command: if version >= 3 {
            // §2: an option is one tag byte, 0 (none) or 1 (some, then the value).
            match r.take("observation.previous_command tag", 1)?[0] {
                0 => None,
                1 => Some([
                    (r.f32("previous_command v lo")?, r.f32("previous_command v hi")?),
                    (r.f32("previous_command omega lo")?, r.f32("previous_command omega hi")?),
                ]),
                tag => return Err(r.err("observation.previous_command", &format!("option tag {tag}"))),
            }
        } else {
            None
        },
    };
    let actions = [
        (r.f32("actions[0].lo")?, r.f32("actions[0].hi")?),
        (r.f32("actions[1].lo")?, r.f32("actions[1].hi")?),
    ];
    let input_scale = r.f32("input_scale")?;
    let provenance = Provenance {
        model: r.str("provenance.model")?,
        recipe: r.str("provenance.recipe")?,
        iterations: r.u32("provenance.iterations")?,
        seed: r.u64("provenance.seed")?,
        git_commit: r.str("provenance.git_commit")?,
    };

    // The layer count comes from the header; with fewer than 2 sizes there are no layers and
    // §5 rejects the header below.
    let mut raw_layers = Vec::new();
    for _ in 1..layer_sizes.len() {
        raw_layers.push(RawLayer {
            weights: r.bytes("weights")?,
            bias: r.bytes("bias")?,
            weight_scales: r.bytes("weight_scales")?,
            requant: r.bytes("requant")?,
            output_scale: r.f32("output_scale")?,
        });
    }
    if r.pos != r.bytes.len() {
        return Err(DecodeError::TrailingBytes(r.bytes.len() - r.pos));
    }

    // 7. Consistency (§5): the header first.
    check_header(numeric, &layer_sizes, &observation, &actions, input_scale).map_err(DecodeError::Header)?;

    let mut layers = Vec::with_capacity(raw_layers.len());
    for (l, raw) in raw_layers.into_iter().enumerate() {
        let (inputs, outputs) = (usize::from(layer_sizes[l]), usize::from(layer_sizes[l + 1]));
        let (elem, ws, rq) = match numeric {
            Numeric::F32 => (4, 0, 0),
            Numeric::Int8 => (1, 4 * outputs, 8 * outputs),
        };
        let sizes = [
            ("weights", elem * inputs * outputs, raw.weights.len()),
            ("bias", 4 * outputs, raw.bias.len()),
            ("weight_scales", ws, raw.weight_scales.len()),
            ("requant", rq, raw.requant.len()),
        ];
        for (field, expected, found) in sizes {
            if expected != found {
                return Err(DecodeError::InconsistentSize { layer: l, field, expected, found });
            }
        }
        let data = match numeric {
            Numeric::F32 => {
                if raw.output_scale != 1.0 {
                    return Err(DecodeError::Header(format!("layer {l}: F32 output_scale is not 1.0")));
                }
                LayerData::F32 { weights: le_f32s(raw.weights), bias: le_f32s(raw.bias) }
            }
            Numeric::Int8 => {
                let weights = raw.weights.iter().map(|&b| b as i8).collect();
                let bias = le_i32s(raw.bias);
                let weight_scales = le_f32s(raw.weight_scales);
                let pairs = le_i32s(raw.requant);
                let requant: Vec<(i32, i32)> = pairs.chunks_exact(2).map(|p| (p[0], p[1])).collect();
                let scale_ok = |s: f32| s.is_finite() && s > 0.0;
                if !scale_ok(raw.output_scale) {
                    return Err(DecodeError::InvalidQuantisation { layer: l, channel: 0 });
                }
                for c in 0..outputs {
                    let (m, s) = requant[c];
                    let m_ok = m == 0 || (1 << 30..=i32::MAX).contains(&m);
                    let s_ok = (-31..=30).contains(&s);
                    if !scale_ok(weight_scales[c]) || !m_ok || !s_ok {
                        return Err(DecodeError::InvalidQuantisation { layer: l, channel: c });
                    }
                }
                LayerData::Int8 { weights, bias, weight_scales, requant }
            }
        };
        layers.push(Layer { inputs, outputs, data, output_scale: raw.output_scale });
    }

    Ok(Model {
        version,
        numeric,
        layer_sizes,
        hidden_activation,
        observation,
        actions,
        input_scale,
        provenance,
        layers,
    })
}

/// The header rules of FORMAT.md §5.
fn check_header(
    numeric: Numeric,
    sizes: &[u16],
    o: &ObservationConfig,
    actions: &[(f32, f32); 2],
    input_scale: f32,
) -> Result<(), String> {
    if !(2..=9).contains(&sizes.len()) {
        return Err(format!("{} layer sizes", sizes.len()));
    }
    if sizes.contains(&0) {
        return Err("a layer size is 0".into());
    }
    if o.scan_beams == 0 || o.scan_fov_deg == 0 || o.pooled_fov_deg == 0 || o.sectors == 0 {
        return Err("an observation count is 0".into());
    }
    if o.pooled_fov_deg > o.scan_fov_deg {
        return Err("pooled_fov_deg > scan_fov_deg".into());
    }
    let (beams, fov, pooled, sectors) = (
        u32::from(o.scan_beams),
        u32::from(o.scan_fov_deg),
        u32::from(o.pooled_fov_deg),
        u32::from(o.sectors),
    );
    if (beams * pooled) % fov != 0 {
        return Err("P is not a whole number".into());
    }
    let p = beams * pooled / fov;
    if (beams - p) % 2 != 0 {
        return Err("scan_beams - P is odd".into());
    }
    if p % sectors != 0 {
        return Err("P is not divisible by sectors".into());
    }
    let inputs = sectors + 2 + if o.previous_command.is_some() { 2 } else { 0 };
    if inputs > 64 {
        return Err("more than 64 inputs".into());
    }
    if u32::from(sizes[0]) != inputs {
        return Err("layer_sizes[0] != sectors + 2 (+ 2 with the previous command)".into());
    }
    for (lo, hi) in o.previous_command.into_iter().flatten() {
        if !lo.is_finite() || !hi.is_finite() || lo >= hi {
            return Err(format!("bad previous-command range [{lo}, {hi}]"));
        }
    }
    if sizes[sizes.len() - 1] != 2 {
        return Err("the last layer size is not 2".into());
    }
    let positive = |x: f32| x.is_finite() && x > 0.0;
    if !positive(o.range_max) || !positive(o.target_cap) {
        return Err("range_max or target_cap not finite and > 0".into());
    }
    for (lo, hi) in actions {
        if !lo.is_finite() || !hi.is_finite() || lo >= hi {
            return Err(format!("bad action range [{lo}, {hi}]"));
        }
    }
    match numeric {
        Numeric::F32 if input_scale != 1.0 => Err("F32 input_scale is not 1.0".into()),
        Numeric::Int8 if !positive(input_scale) => Err("Int8 input_scale not finite and > 0".into()),
        _ => Ok(()),
    }
}

// ---------------------------------------------------------------------------------------------
// The semantics (FORMAT.md §4).
// ---------------------------------------------------------------------------------------------

/// The observation of §4, in f64.
fn observe_f64(o: &ObservationConfig, scan: &[f32], target: (f32, f32), previous: (f32, f32)) -> Vec<f64> {
    let beams = usize::from(o.scan_beams);
    let p = beams * usize::from(o.pooled_fov_deg) / usize::from(o.scan_fov_deg);
    let start = (beams - p) / 2;
    let per_sector = p / usize::from(o.sectors);
    let r_max = f64::from(o.range_max);
    // FORMAT.md §4 says "finite r >= 0.020 m stays r" without saying in which precision. The
    // runtime compares the f32 range with the f32 constant 0.020 (0.0199999995529651641845703125),
    // so a beam reading exactly 0.02_f32 is kept. Comparing in f64 with the real 0.020 would map
    // it to 0 instead; the hand-made scans below include that value.
    const R_MIN: f32 = 0.020;
    let mapped = |r: f32| {
        if r == f32::INFINITY {
            r_max
        } else if r.is_finite() && r >= R_MIN {
            f64::from(r)
        } else {
            0.0
        }
    };
    let mut out: Vec<f64> = (0..usize::from(o.sectors))
        .map(|s| {
            let first = start + s * per_sector;
            let d = scan[first..first + per_sector].iter().map(|&r| mapped(r)).fold(f64::INFINITY, f64::min);
            1.0 - 2.0 * d.min(r_max) / r_max
        })
        .collect();
    let (x, y) = (f64::from(target.0), f64::from(target.1));
    let cap = f64::from(o.target_cap);
    out.push(y.atan2(x) / std::f64::consts::PI);
    out.push(1.0 - 2.0 * x.hypot(y).min(cap) / cap);
    if let Some(ranges) = o.previous_command {
        // §4: 2 (u - lo) / (hi - lo) - 1, clamped to [-1, 1]; NaN reads as 0.
        for ((lo, hi), u) in ranges.into_iter().zip([previous.0, previous.1]) {
            let t = 2.0 * (f64::from(u) - f64::from(lo)) / (f64::from(hi) - f64::from(lo)) - 1.0;
            out.push(if t.is_nan() { 0.0 } else { t.clamp(-1.0, 1.0) });
        }
    }
    out
}

/// The F32 network of §4, evaluated in f64, de-normalised: `[v, omega]`.
fn forward_f64(model: &Model, input: &[f64]) -> [f64; 2] {
    let mut x = input.to_vec();
    for (l, layer) in model.layers.iter().enumerate() {
        let LayerData::F32 { weights, bias } = &layer.data else { panic!("not an F32 model") };
        let last = l + 1 == model.layers.len();
        x = (0..layer.outputs)
            .map(|c| {
                let row = &weights[c * layer.inputs..(c + 1) * layer.inputs];
                let z =
                    f64::from(bias[c]) + row.iter().zip(&x).map(|(&w, &xi)| f64::from(w) * xi).sum::<f64>();
                match (last, model.hidden_activation) {
                    (true, _) | (false, Activation::Tanh) => z.tanh(),
                    (false, Activation::Relu) => z.max(0.0),
                }
            })
            .collect();
    }
    let denorm = |t: f64, (lo, hi): (f32, f32)| {
        let (lo, hi) = (f64::from(lo), f64::from(hi));
        lo + (hi - lo) * (t + 1.0) / 2.0
    };
    [denorm(x[0], model.actions[0]), denorm(x[1], model.actions[1])]
}

/// `round(32768·tanh(k/32))`, capped at 32767, for k = 0..=256.
fn tanh_table() -> Vec<i32> {
    (0..=256).map(|k| ((32768.0 * (f64::from(k) / 32.0).tanh()).round() as i32).min(32767)).collect()
}

/// SaturatingRoundingDoublingHighMul.
fn srdhm(a: i32, m: i32) -> i32 {
    if a == i32::MIN && m == i32::MIN {
        return i32::MAX;
    }
    let p = i64::from(a) * i64::from(m);
    let nudge: i64 = if p >= 0 { 1 << 30 } else { 1 - (1 << 30) };
    i32::try_from((p + nudge) / (1i64 << 31)).expect("SRDHM result fits i32")
}

/// RoundingDivideByPOT, with an arithmetic shift.
fn rdbpot(h: i32, right: u32) -> i32 {
    let h = i64::from(h);
    let mask = (1i64 << right) - 1;
    let rem = h & mask;
    let thr = (mask >> 1) + i64::from(h < 0);
    i32::try_from((h >> right) + i64::from(rem > thr)).expect("RDBPOT result fits i32")
}

/// TFLite's `MultiplyByQuantizedMultiplier`.
fn requantise(acc: i32, m: i32, s: i32) -> i32 {
    let left = s.max(0) as u32;
    let right = (-s).max(0) as u32;
    let a = (i64::from(acc) << left).clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32;
    rdbpot(srdhm(a, m), right)
}

/// `T(u)`: Q3.12 in, Q15 out, by the interpolated table.
fn tanh_q15(table: &[i32], u: i32) -> i32 {
    let a = u.unsigned_abs().min(32767) as usize;
    let (k, f) = (a >> 7, (a & 127) as i32);
    let y = table[k] + (((table[k + 1] - table[k]) * f + 64) >> 7);
    if u < 0 { -y } else { y }
}

/// The Int8 pipeline of §4 on an already built f32 observation: `[v, omega]`.
fn act_int8(model: &Model, table: &[i32], obs: &[f32]) -> [f32; 2] {
    let mut q: Vec<i32> =
        obs.iter().map(|&x| (x / model.input_scale).round().clamp(-127.0, 127.0) as i32).collect();
    let mut t_out = [0.0f32; 2];
    for (l, layer) in model.layers.iter().enumerate() {
        let LayerData::Int8 { weights, bias, requant, .. } = &layer.data else { panic!("not an Int8 model") };
        let last = l + 1 == model.layers.len();
        let mut next = Vec::with_capacity(layer.outputs);
        for c in 0..layer.outputs {
            let row = &weights[c * layer.inputs..(c + 1) * layer.inputs];
            let dot: i32 = row.iter().zip(&q).map(|(&w, &qi)| i32::from(w) * qi).sum();
            let acc = dot.saturating_add(bias[c]);
            let (m, s) = requant[c];
            let r = requantise(acc, m, s);
            if last || model.hidden_activation == Activation::Tanh {
                let u = r.clamp(-32768, 32767);
                let t = tanh_q15(table, u);
                if last {
                    t_out[c] = t as f32 / 32768.0;
                } else if model.version == 1 {
                    // §4, version 1: scale 1/128, (t + 128) >> 8.
                    next.push(((t + 128) >> 8).clamp(-127, 127));
                } else {
                    // §4, version 2: scale 1/127, round(127 t / 32768) with halves up.
                    next.push((127 * t + 16384).div_euclid(32768).clamp(-127, 127));
                }
            } else {
                next.push(r.clamp(0, 127));
            }
        }
        q = next;
    }
    let denorm = |t: f32, (lo, hi): (f32, f32)| lo + (hi - lo) * (t + 1.0) * 0.5;
    [denorm(t_out[0], model.actions[0]), denorm(t_out[1], model.actions[1])]
}

// ---------------------------------------------------------------------------------------------
// Helpers for the tests.
// ---------------------------------------------------------------------------------------------

fn read(path: &str) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("reading {path}: {e}"))
}

/// One sample: a scan, a target and the previous command.
type Sample = (Vec<f32>, policy_core::Target, policy_core::Action);

/// The synthetic samples, plus a few hand-made scans that exercise every branch of the range
/// mapping of §4 (+inf, -inf, NaN, 0, negative, below and at 0.020 m, beyond r_max), and
/// previous commands outside the ranges and not finite.
fn observation_samples(seed: u64) -> Vec<Sample> {
    let mut out: Vec<_> = firmware_sim::synthetic::samples(SAMPLES, seed)
        .into_iter()
        .map(|s| (s.scan, s.target, s.previous))
        .collect();
    let specials = [
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        0.0,
        -0.0,
        -1.0,
        1e-3,
        0.019,
        0.02_f32.next_down(),
        0.02,
        0.02_f32.next_up(),
        0.0201,
        0.5,
        9.99,
        10.0,
        25.0,
    ];
    for (i, &special) in specials.iter().enumerate() {
        // A scan of 5 m everywhere, with the special value in every other sector.
        let mut scan = vec![5.0f32; 1080];
        for s in (0..36).step_by(2) {
            scan[180 + s * 20 + (i + s) % 20] = special;
        }
        let target = policy_core::Target { x: 3.0 - i as f32, y: -2.0 + 0.5 * i as f32 };
        let previous = policy_core::Action { v: special, omega: -special };
        out.push((scan, target, previous));
    }
    // All beams +inf, and a target at the origin and far away.
    let stop = policy_core::Action { v: 0.0, omega: 0.0 };
    out.push((vec![f32::INFINITY; 1080], policy_core::Target { x: 0.0, y: 0.0 }, stop));
    out.push((vec![f32::NAN; 1080], policy_core::Target { x: -50.0, y: 1e-3 }, stop));
    out
}

// ---------------------------------------------------------------------------------------------
// The tests.
// ---------------------------------------------------------------------------------------------

#[test]
fn decodes_shipped_example_files() {
    for (path, numeric) in [(F32_FILE, Numeric::F32), (INT8_FILE, Numeric::Int8)] {
        let bytes = read(path);
        let model = decode(&bytes).unwrap_or_else(|e| panic!("{path}: {e}"));
        let policy = policy_core::Policy::from_bytes(&bytes).unwrap_or_else(|e| panic!("{path}: {e:?}"));
        let h = policy.model().header();

        assert_eq!(model.numeric, numeric, "{path}");
        let runtime_numeric = match h.numeric {
            policy_core::weights::NumericKind::F32 => Numeric::F32,
            policy_core::weights::NumericKind::Int8 => Numeric::Int8,
        };
        assert_eq!(model.numeric, runtime_numeric, "{path}");
        assert_eq!(&model.layer_sizes[..], &h.layer_sizes[..], "{path}");
        let runtime_activation = match h.hidden_activation {
            policy_core::weights::Activation::Tanh => Activation::Tanh,
            policy_core::weights::Activation::Relu => Activation::Relu,
        };
        assert_eq!(model.hidden_activation, runtime_activation, "{path}");

        let o = &h.observation;
        assert_eq!(
            model.observation,
            ObservationConfig {
                scan_beams: o.scan_beams,
                scan_fov_deg: o.scan_fov_deg,
                pooled_fov_deg: o.pooled_fov_deg,
                sectors: o.sectors,
                range_max: o.range_max,
                target_cap: o.target_cap,
                previous_command: o.previous_command.map(|r| r.map(|r| (r.lo, r.hi))),
            },
            "{path}"
        );
        for (mine, theirs) in model.actions.iter().zip(&h.actions) {
            assert_eq!(mine.0.to_bits(), theirs.lo.to_bits(), "{path}");
            assert_eq!(mine.1.to_bits(), theirs.hi.to_bits(), "{path}");
        }
        assert_eq!(model.input_scale.to_bits(), h.input_scale.to_bits(), "{path}");
        let p = &h.provenance;
        assert_eq!(model.provenance.model, p.model, "{path}");
        assert_eq!(model.provenance.recipe, p.recipe, "{path}");
        assert_eq!(model.provenance.iterations, p.iterations, "{path}");
        assert_eq!(model.provenance.seed, p.seed, "{path}");
        assert_eq!(model.provenance.git_commit, p.git_commit, "{path}");

        // The values FORMAT.md §7 spells out for the example files.
        assert_eq!(model.layer_sizes, [38, 1000, 300, 100, 2], "{path}");
        assert_eq!(model.hidden_activation, Activation::Tanh, "{path}");
        assert_eq!(
            model.observation,
            ObservationConfig {
                scan_beams: 1080,
                scan_fov_deg: 270,
                pooled_fov_deg: 180,
                sectors: 36,
                range_max: 10.0,
                target_cap: 10.0,
                previous_command: None,
            },
            "{path}"
        );
        assert_eq!(model.actions, [(0.0, 1.0), (-1.0, 1.0)], "{path}");
        assert_eq!(model.provenance.model, "example-random", "{path}");
        match numeric {
            Numeric::F32 => assert_eq!(model.input_scale, 1.0),
            Numeric::Int8 => {
                assert_eq!(model.input_scale.to_bits(), 0x3C01_0204);
                let last = model.layers.last().unwrap();
                assert_eq!(last.output_scale, 1.0 / 32768.0);
                for layer in &model.layers[..model.layers.len() - 1] {
                    assert_eq!(layer.output_scale, 1.0 / 127.0, "hidden tanh output_scale (version 2)");
                }
            }
        }

        // Every layer has the right shapes.
        assert_eq!(model.layers.len(), model.layer_sizes.len() - 1);
        for (l, layer) in model.layers.iter().enumerate() {
            assert_eq!(layer.inputs, usize::from(model.layer_sizes[l]));
            assert_eq!(layer.outputs, usize::from(model.layer_sizes[l + 1]));
            let n = layer.inputs * layer.outputs;
            match &layer.data {
                LayerData::F32 { weights, bias } => {
                    assert_eq!((weights.len(), bias.len()), (n, layer.outputs));
                    assert!(weights.iter().chain(bias).all(|w| w.is_finite()));
                }
                LayerData::Int8 { weights, bias, weight_scales, requant } => {
                    assert_eq!(weights.len(), n);
                    assert_eq!(
                        (bias.len(), weight_scales.len(), requant.len()),
                        (layer.outputs, layer.outputs, layer.outputs)
                    );
                }
            }
        }

        println!(
            "{path}: {:?}, {:?}, {} bytes, provenance {:?}",
            model.numeric,
            model.layer_sizes,
            bytes.len(),
            model.provenance
        );
    }
}

#[test]
fn f64_reference_matches_f32_runtime() {
    f64_reference_matches_f32_runtime_on(F32_FILE);
}

#[test]
fn f64_reference_matches_f32_runtime_on_a_network_that_reads_its_previous_command() {
    f64_reference_matches_f32_runtime_on(COMMAND_F32_FILE);
}

fn f64_reference_matches_f32_runtime_on(path: &str) {
    let bytes = read(path);
    let model = decode(&bytes).unwrap_or_else(|e| panic!("{path}: {e}"));
    assert_eq!(model.numeric, Numeric::F32);
    let policy = policy_core::Policy::from_bytes(&bytes).expect("the runtime accepts the F32 example");
    let header = policy.model().header();
    let mut ws = policy_core::mlp::DefaultWorkspace::new();

    let (mut max_obs_err, mut max_v_err, mut max_omega_err) = (0.0f64, 0.0f64, 0.0f64);
    // The same network fed the runtime's own f32 observation: isolates the forward pass.
    let mut max_forward_only_err = 0.0f64;
    let samples = observation_samples(11);
    for (i, (scan, target, previous)) in samples.iter().enumerate() {
        let mut obs = vec![0.0f32; usize::from(model.layer_sizes[0])];
        policy_core::obs::observe(&header.observation, scan, *target, *previous, &mut obs[..])
            .unwrap_or_else(|e| panic!("sample {i}: observe failed: {e:?}"));
        let mine = observe_f64(&model.observation, scan, (target.x, target.y), (previous.v, previous.omega));
        assert_eq!(mine.len(), obs.len());
        for (j, (&a, &b)) in mine.iter().zip(&obs).enumerate() {
            let err = (a - f64::from(b)).abs();
            assert!(err <= 1e-5, "sample {i}, input {j}: reference {a}, observe {b}");
            max_obs_err = max_obs_err.max(err);
        }

        let action = policy.act(&obs, &mut ws).unwrap_or_else(|e| panic!("sample {i}: act failed: {e:?}"));
        let [v_ref, omega_ref] = forward_f64(&model, &mine);
        let (dv, domega) = ((v_ref - f64::from(action.v)).abs(), (omega_ref - f64::from(action.omega)).abs());
        assert!(dv <= 1e-5, "sample {i}: v reference {v_ref}, runtime {}", action.v);
        assert!(domega <= 1e-5, "sample {i}: omega reference {omega_ref}, runtime {}", action.omega);
        max_v_err = max_v_err.max(dv);
        max_omega_err = max_omega_err.max(domega);

        let runtime_input: Vec<f64> = obs.iter().map(|&x| f64::from(x)).collect();
        let [v2, omega2] = forward_f64(&model, &runtime_input);
        let e = (v2 - f64::from(action.v)).abs().max((omega2 - f64::from(action.omega)).abs());
        max_forward_only_err = max_forward_only_err.max(e);
    }
    println!(
        "{path}: f64 reference vs f32 runtime over {} observations: max |obs err| {max_obs_err:.3e}, \
         max |v err| {max_v_err:.3e}, max |omega err| {max_omega_err:.3e} \
         (forward pass alone, on the runtime's observation: {max_forward_only_err:.3e})",
        samples.len()
    );
}

#[test]
fn int8_reference_is_bit_exact() {
    int8_reference_is_bit_exact_on(INT8_FILE, 2);
}

#[test]
fn int8_reference_is_bit_exact_on_a_network_that_reads_its_previous_command() {
    int8_reference_is_bit_exact_on(COMMAND_INT8_FILE, 3);
}

/// A file written by the exporter of format version 1 (commit aac3f80, `trainer export --init
/// he --hidden 8,4 --numeric int8 --seed 3`): today's runtime still runs it as quantised then.
#[test]
fn int8_reference_is_bit_exact_on_a_version_1_file() {
    int8_reference_is_bit_exact_on(V1_INT8_FILE, 1);
}

fn int8_reference_is_bit_exact_on(path: &str, version: u64) {
    let bytes = read(path);
    let model = decode(&bytes).unwrap_or_else(|e| panic!("{path}: {e}"));
    assert_eq!(model.version, version, "{path}");
    let hidden_scale = if version == 1 { 1.0 / 128.0 } else { 1.0 / 127.0 };
    for layer in &model.layers[..model.layers.len() - 1] {
        assert_eq!(layer.output_scale, hidden_scale, "{path}: hidden tanh output_scale");
    }
    assert_eq!(model.numeric, Numeric::Int8);
    let policy = policy_core::Policy::from_bytes(&bytes).expect("the runtime accepts the Int8 example");
    let header = policy.model().header();
    let mut ws = policy_core::mlp::DefaultWorkspace::new();
    let table = tanh_table();
    assert_eq!((table[0], table[32], table[256]), (0, 24956, 32767));

    let samples = observation_samples(12);
    let mut distinct = std::collections::HashSet::new();
    for (i, (scan, target, previous)) in samples.iter().enumerate() {
        let mut obs = vec![0.0f32; usize::from(model.layer_sizes[0])];
        policy_core::obs::observe(&header.observation, scan, *target, *previous, &mut obs[..])
            .unwrap_or_else(|e| panic!("sample {i}: observe failed: {e:?}"));
        let action = policy.act(&obs, &mut ws).unwrap_or_else(|e| panic!("sample {i}: act failed: {e:?}"));
        let [v, omega] = act_int8(&model, &table, &obs);
        distinct.insert((v.to_bits(), omega.to_bits()));
        assert_eq!(
            (v.to_bits(), omega.to_bits()),
            (action.v.to_bits(), action.omega.to_bits()),
            "sample {i}: reference ({v}, {omega}), runtime ({}, {})",
            action.v,
            action.omega
        );
    }
    // The comparison means something only if the outputs actually vary with the input.
    assert!(distinct.len() > SAMPLES / 2, "only {} distinct int8 actions", distinct.len());
    println!(
        "int8 reference matched the runtime bit for bit on {} observations ({} distinct actions)",
        samples.len(),
        distinct.len()
    );
}

#[test]
fn corrupted_crc_is_detected_by_the_independent_decoder() {
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926, "the CRC-32/ISO-HDLC check value");

    let bytes = read(F32_FILE);
    assert!(decode(&bytes).is_ok());
    // The body starts after magic (4), version (1) and the body-length varint.
    let mut pos = 5;
    let body_len = read_varint(&bytes, &mut pos, 5, u64::from(u32::MAX)).unwrap() as usize;
    for offset in [0, body_len / 2, body_len - 1] {
        let mut corrupted = bytes.clone();
        corrupted[pos + offset] ^= 0x01;
        match decode(&corrupted) {
            Err(DecodeError::ChecksumMismatch { stored, computed }) => assert_ne!(stored, computed),
            other => panic!("body byte {offset} flipped: expected a checksum mismatch, got {other:?}"),
        }
        assert!(policy_core::Policy::from_bytes(&corrupted).is_err(), "the runtime accepts a corrupted file");
    }
    // A corrupted stored CRC is caught the same way.
    let mut corrupted = bytes.clone();
    let last = corrupted.len() - 1;
    corrupted[last] ^= 0x80;
    assert!(matches!(decode(&corrupted), Err(DecodeError::ChecksumMismatch { .. })));
}

#[test]
fn decodes_a_version_3_file_that_reads_its_previous_command() {
    for path in [COMMAND_F32_FILE, COMMAND_INT8_FILE] {
        let model = decode(&read(path)).unwrap_or_else(|e| panic!("{path}: {e}"));
        assert_eq!(model.version, 3, "{path}");
        assert_eq!(model.layer_sizes, [40, 64, 32, 2], "{path}");
        let half_pi = std::f32::consts::FRAC_PI_2;
        // FORMAT.md §3: forward-only v up to the Kobuki's 0.7 m/s, omega within pi/2.
        assert_eq!(model.observation.previous_command, Some([(0.0, 0.7), (-half_pi, half_pi)]), "{path}");
        assert_eq!(model.actions, [(0.0, 0.7), (-half_pi, half_pi)], "{path}");
    }
    // A version-3 file whose option tag is neither 0 nor 1 is malformed, not guessed at.
    let mut bytes = read(COMMAND_F32_FILE);
    let tag = bytes.windows(8).position(|w| w == [0, 0, 0x20, 0x41, 0, 0, 0x20, 0x41]).unwrap() + 8;
    assert_eq!(bytes[tag], 1);
    bytes[tag] = 2;
    let crc_at = bytes.len() - 4;
    let crc = crc32(&bytes[..crc_at]);
    bytes[crc_at..].copy_from_slice(&crc.to_le_bytes());
    assert!(matches!(decode(&bytes), Err(DecodeError::Malformed(_))), "{:?}", decode(&bytes));
    assert!(policy_core::Policy::from_bytes(&bytes).is_err());
}
