//! Any byte string is either rejected with a typed error or decodes into a model that runs.
//!
//! Each input is tried twice: as a whole file (as it would come from flash), and as a body
//! framed with a correct header and CRC, so that mutations reach the postcard parser and the
//! validation behind the checksum.
#![no_main]

use libfuzzer_sys::fuzz_target;
use policy_core::Policy;
use policy_core::crc32::crc32;
use policy_core::mlp::DefaultWorkspace;

fn framed(body: &[u8]) -> Vec<u8> {
    let mut file = b"RIPW\x01".to_vec();
    let mut len = body.len();
    while len >= 0x80 {
        file.push((len as u8 & 0x7F) | 0x80);
        len >>= 7;
    }
    file.push(len as u8);
    file.extend_from_slice(body);
    let crc = crc32(&file);
    file.extend_from_slice(&crc.to_le_bytes());
    file
}

fn exercise(bytes: &[u8]) {
    let Ok(policy) = Policy::from_bytes(bytes) else { return };
    let mut workspace = DefaultWorkspace::new();
    let config = policy.model().header().observation;
    let scan = vec![2.5f32; usize::from(config.scan_beams)];
    // A model that decodes must run (or refuse with a typed error) without panicking.
    let previous = policy_core::Action { v: 0.3, omega: -0.2 };
    let _ = policy.step(&scan, policy_core::Target { x: 1.0, y: -0.5 }, previous, &mut workspace);
}

fuzz_target!(|data: &[u8]| {
    exercise(data);
    exercise(&framed(data));
});
