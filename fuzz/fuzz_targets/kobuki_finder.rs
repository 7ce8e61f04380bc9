//! Any byte stream, in any split: the packet finder never panics, every packet it emits has
//! a valid checksum, every sub-payload walk terminates, and it accounts for every byte.
#![no_main]

use kobuki_protocol::{Event, PacketFinder, Resync, checksum};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for resync in [Resync::Reference, Resync::Rescan] {
        let mut finder = PacketFinder::new(resync);
        let (mut packet_bytes, mut dropped) = (0usize, 0usize);
        // Split the stream where the data says, so that every chunking is explored.
        let split = data.first().map_or(1, |&b| usize::from(b % 17) + 1);
        for chunk in data.chunks(split) {
            finder.feed(chunk, |event| match event {
                Event::Packet(packet) => {
                    let bytes = packet.as_bytes();
                    assert_eq!(checksum(&bytes[2..bytes.len() - 1]), bytes[bytes.len() - 1]);
                    packet_bytes += bytes.len();
                    for feedback in packet.feedback() {
                        let _ = feedback;
                    }
                }
                Event::Dropped(d) => dropped += d.count,
            });
        }
        finder.finish(|event| {
            if let Event::Dropped(d) = event {
                dropped += d.count;
            }
        });
        if resync == Resync::Reference {
            assert_eq!(packet_bytes + dropped, data.len(), "every byte is a packet byte or dropped");
        }
    }
});
