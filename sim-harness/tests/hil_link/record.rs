//! H-9: the plant's flight recorder against the plant's own counts.

use causal_probe_link::LinkStats;
use causal_probe_sim::link::faults::LinkInjected;
use serde_json::Value;
use std::path::Path;

/// The plant's flight recorder (still running: the file has no footer yet) holds every frame
/// the plant counted and a warning for every fault it injected or a gap it saw, in time order.
pub fn recorded_as_counted(record: &Path, pl: &LinkStats, injected: &LinkInjected) {
    use foxglove::Decode;
    let bytes = std::fs::read(record).unwrap();
    let (mut frames_in, mut frames_out, mut bytes_in, mut bytes_out) = (0u64, 0u64, 0u64, 0u64);
    let (mut dropped_requests, mut reply_faults, mut gaps, mut last) = (0u64, 0u64, 0u64, 0u64);
    // Without a footer the stream ends in an error after the last record on disk.
    for m in mcap::MessageStream::new(&bytes).unwrap().map_while(Result::ok) {
        assert!(m.log_time >= last, "time order");
        last = m.log_time;
        match m.channel.topic.as_str() {
            "/link/frames" => {
                let v: Value = serde_json::from_slice(&m.data).unwrap();
                let n = v["bytes"].as_u64().unwrap();
                if v["dir"] == "in" {
                    (frames_in, bytes_in) = (frames_in + 1, bytes_in + n);
                } else {
                    (frames_out, bytes_out) = (frames_out + 1, bytes_out + n);
                }
            }
            "/link/log" => {
                let log = foxglove::schemas::Log::decode(&m.data[..]).unwrap();
                let text = log.message.as_str();
                dropped_requests += u64::from(text.starts_with("injected: dropped request"));
                reply_faults += u64::from(text.starts_with("injected:") && text.contains("(reply "));
                gaps += u64::from(text.starts_with("sequence gap"));
            }
            t => panic!("unexpected topic {t}"),
        }
    }
    assert_eq!(
        (frames_in, bytes_in),
        (pl.frames_in, pl.bytes_in),
        "every request the plant counted is recorded"
    );
    assert_eq!(
        (frames_out, bytes_out),
        (pl.frames_out, pl.bytes_out),
        "every reply sent is recorded"
    );
    assert_eq!(dropped_requests, injected.dropped_requests);
    assert_eq!(
        reply_faults,
        injected.dropped_replies + injected.corrupted_replies + injected.delayed_replies
    );
    assert_eq!(gaps, pl.gaps);
}
