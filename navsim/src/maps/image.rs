//! Map images: decoding PGM (P2 and P5, any maxval up to 65535) and PNG into 8-bit samples, the
//! way map_server's SDL_image sees them, and encoding the PGM files we write.
//!
//! The format is told by the file's first bytes, not its name, as SDL_image does.

use super::error::MapError;
use std::path::Path;

/// A decoded image: rows top first, `channels` 8-bit samples per pixel: 1 (grey), 3 (RGB) or
/// 4 (RGBA, alpha last).
#[derive(Clone, Debug, PartialEq)]
pub struct Raster {
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Samples per pixel.
    pub channels: usize,
    /// `width * height * channels` samples.
    pub samples: Vec<u8>,
}

/// Why an image could not be decoded.
#[derive(Clone, Debug, PartialEq)]
pub enum DecodeError {
    /// Truncated or malformed.
    Malformed(String),
    /// Well-formed, but not a format or colour type we read.
    Unsupported(String),
}

/// The largest image we accept (2^28 pixels, a 16 km square map at 1 cm), so that a corrupt
/// header cannot make us allocate without bound.
const MAX_PIXELS: usize = 1 << 28;

const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";

/// Decodes a PGM or PNG file's bytes.
pub fn decode(bytes: &[u8]) -> Result<Raster, DecodeError> {
    match bytes {
        [b'P', b'2' | b'5', ..] => decode_pgm(bytes),
        [b'P', kind @ (b'1' | b'3' | b'4' | b'6' | b'7'), ..] => Err(DecodeError::Unsupported(format!(
            "netpbm P{} (PBM, PPM or PAM): use PGM (P2 or P5) or PNG",
            char::from(*kind)
        ))),
        _ if bytes.starts_with(PNG_SIGNATURE) => decode_png(bytes),
        _ => Err(DecodeError::Unsupported("not a PGM (P2/P5) or PNG file".into())),
    }
}

/// Reads the whitespace-separated tokens of a netpbm header, skipping `#` comments (which run
/// to the end of the line).
struct Tokens<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Tokens<'a> {
    fn next(&mut self) -> Option<&'a [u8]> {
        loop {
            match self.bytes.get(self.at)? {
                b'#' => {
                    while self.bytes.get(self.at).is_some_and(|&b| b != b'\n' && b != b'\r') {
                        self.at += 1;
                    }
                }
                b if b.is_ascii_whitespace() => self.at += 1,
                _ => break,
            }
        }
        let start = self.at;
        while self.bytes.get(self.at).is_some_and(|b| !b.is_ascii_whitespace() && *b != b'#') {
            self.at += 1;
        }
        Some(&self.bytes[start..self.at])
    }

    fn number(&mut self, what: &str) -> Result<usize, DecodeError> {
        let token = self.next().ok_or_else(|| DecodeError::Malformed(format!("missing {what}")))?;
        std::str::from_utf8(token)
            .ok()
            .filter(|s| s.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| DecodeError::Malformed(format!("{what} `{}`", String::from_utf8_lossy(token))))
    }
}

fn decode_pgm(bytes: &[u8]) -> Result<Raster, DecodeError> {
    let binary = bytes[1] == b'5';
    let mut tokens = Tokens { bytes, at: 2 };
    let width = tokens.number("width")?;
    let height = tokens.number("height")?;
    let maxval = tokens.number("maxval")?;
    if width == 0 || height == 0 {
        return Err(DecodeError::Malformed(format!("empty image {width}x{height}")));
    }
    if width.checked_mul(height).is_none_or(|n| n > MAX_PIXELS) {
        return Err(DecodeError::Unsupported(format!("{width}x{height} pixels is too large")));
    }
    if !(1..=65535).contains(&maxval) {
        return Err(DecodeError::Malformed(format!("maxval {maxval} is outside 1..=65535")));
    }
    let count = width * height;
    let values: Vec<usize> = if binary {
        // Exactly one whitespace byte separates maxval from the raster (netpbm pgm(5)).
        if !bytes.get(tokens.at).is_some_and(|b| b.is_ascii_whitespace()) {
            return Err(DecodeError::Malformed("no raster after the header".into()));
        }
        let raster = &bytes[tokens.at + 1..];
        let size = if maxval < 256 { 1 } else { 2 };
        if raster.len() < count * size {
            return Err(DecodeError::Malformed(format!(
                "truncated: {} bytes of pixels, expected {}",
                raster.len(),
                count * size
            )));
        }
        // Two-byte samples are big-endian (pgm(5)). Bytes after the raster (a second image of
        // a multi-image file) are ignored.
        raster[..count * size]
            .chunks_exact(size)
            .map(|c| c.iter().fold(0, |acc, &b| (acc << 8) | usize::from(b)))
            .collect()
    } else {
        (0..count)
            .map(|_| tokens.number("pixel"))
            .collect::<Result<_, _>>()
            .map_err(|_| DecodeError::Malformed(format!("expected {count} ASCII pixel values")))?
    };
    if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| **v > maxval) {
        return Err(DecodeError::Malformed(format!("pixel {i} is {v}, above maxval {maxval}")));
    }
    // Rescale to 0..=255 with rounding, as SDL_image does for maxval < 255; 16-bit values lose
    // their low bits, which map_server's 8-bit thresholds could not use anyway.
    let samples = values.iter().map(|&v| ((v * 255 + maxval / 2) / maxval) as u8).collect();
    Ok(Raster { width, height, channels: 1, samples })
}

fn decode_png(bytes: &[u8]) -> Result<Raster, DecodeError> {
    let malformed = |e: png::DecodingError| DecodeError::Malformed(e.to_string());
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    // 16-bit samples are cut to 8 bits (SDL_image: png_set_strip_16). No EXPAND: it would turn
    // a tRNS colour key into an alpha channel, which map_server never sees.
    decoder.set_transformations(png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().map_err(malformed)?;
    let (colour, depth) = reader.output_color_type();
    let (width, height) = {
        let info = reader.info();
        (info.width as usize, info.height as usize)
    };
    if width.checked_mul(height).is_none_or(|n| n > MAX_PIXELS) {
        return Err(DecodeError::Unsupported(format!("{width}x{height} pixels is too large")));
    }
    let size = reader.output_buffer_size().ok_or_else(|| DecodeError::Unsupported("too large".into()))?;
    let mut buffer = vec![0; size];
    let frame = reader.next_frame(&mut buffer).map_err(malformed)?;
    let line = frame.line_size;
    let rows = buffer[..frame.buffer_size()].chunks_exact(line);
    let samples: Vec<u8> = match colour {
        png::ColorType::Grayscale => {
            // Below 8 bits, grey levels are packed MSB first; scale them to 0..=255.
            let bits = depth as usize;
            let levels = (1usize << bits) - 1;
            rows.flat_map(|row| {
                (0..width).map(move |i| {
                    let v = if bits == 8 {
                        usize::from(row[i])
                    } else {
                        (usize::from(row[i * bits / 8]) >> (8 - bits - (i * bits) % 8)) & levels
                    };
                    (v * 255 / levels) as u8
                })
            })
            .collect()
        }
        // SDL_image turns grey+alpha into RGBA (png_set_gray_to_rgb), so map_server averages
        // the grey level three times with the alpha once.
        png::ColorType::GrayscaleAlpha => {
            rows.flat_map(|row| row.chunks_exact(2).flat_map(|p| [p[0], p[0], p[0], p[1]])).collect()
        }
        png::ColorType::Rgb | png::ColorType::Rgba => rows.flatten().copied().collect(),
        png::ColorType::Indexed => {
            // map_server would threshold the palette indices, not the colours: meaningless.
            return Err(DecodeError::Unsupported(
                "indexed-colour (palette) PNG: save it as greyscale, RGB or RGBA".into(),
            ));
        }
    };
    let channels = samples.len() / (width * height);
    Ok(Raster { width, height, channels, samples })
}

/// A binary PGM (P5, maxval 255) of grey levels, rows top first, with a comment line.
pub fn encode_pgm(width: usize, height: usize, grey: &[u8], comment: &str) -> Vec<u8> {
    debug_assert_eq!(grey.len(), width * height);
    let mut out = format!("P5\n# {comment}\n{width} {height}\n255\n").into_bytes();
    out.extend_from_slice(grey);
    out
}

/// Decodes the bytes of the image file `path`, with errors that name it.
pub fn decode_file(path: &Path, bytes: &[u8]) -> Result<Raster, MapError> {
    decode(bytes).map_err(|e| match e {
        DecodeError::Malformed(message) => MapError::Image { path: path.to_path_buf(), message },
        DecodeError::Unsupported(message) => MapError::UnsupportedImage { path: path.to_path_buf(), message },
    })
}
