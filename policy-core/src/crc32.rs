//! CRC-32 as used by zlib, PNG and Ethernet (ISO-HDLC): reflected polynomial 0xEDB88320,
//! initial value 0xFFFFFFFF, final XOR 0xFFFFFFFF. Check value: CRC-32("123456789") = 0xCBF43926.
//!
//! Table-driven (one 1 KiB table, built at compile time): about 1 byte per cycle, which checks a
//! 1.5 MB f32 weights file in a few milliseconds on the host and once at boot on the controller.

/// Reflected generator polynomial of CRC-32/ISO-HDLC.
const POLYNOMIAL: u32 = 0xEDB8_8320;

const TABLE: [u32; 256] = build_table();

// Evaluated at compile time only: an out-of-bounds index would be a build error, not a panic.
#[allow(clippy::indexing_slicing)]
const fn build_table() -> [u32; 256] {
    let mut table = [0u32; 256];
    let mut byte = 0;
    while byte < 256 {
        let mut crc = byte as u32;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ POLYNOMIAL } else { crc >> 1 };
            bit += 1;
        }
        table[byte] = crc;
        byte += 1;
    }
    table
}

/// CRC-32 of `bytes`.
pub fn crc32(bytes: &[u8]) -> u32 {
    !bytes.iter().fold(!0u32, |crc, &b| {
        // `(crc ^ b) & 0xFF` is always < 256, so the lookup cannot miss; `get` keeps the
        // no-panic guarantee visible to clippy without a branch the optimiser keeps.
        let index = ((crc ^ u32::from(b)) & 0xFF) as usize;
        TABLE.get(index).copied().unwrap_or(0) ^ (crc >> 8)
    })
}

#[cfg(test)]
mod tests {
    use super::crc32;

    /// Bit-by-bit CRC-32 straight from the definition, independent of the table.
    fn crc32_bitwise(bytes: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                let mask = (crc & 1).wrapping_neg();
                crc = (crc >> 1) ^ (0xEDB8_8320 & mask);
            }
        }
        !crc
    }

    #[test]
    fn standard_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    #[test]
    fn agrees_with_bitwise_definition() {
        let data: [u8; 300] = core::array::from_fn(|i| (i * 7 + 3) as u8);
        for len in [0, 1, 2, 63, 64, 255, 300] {
            assert_eq!(crc32(&data[..len]), crc32_bitwise(&data[..len]), "len {len}");
        }
    }
}
