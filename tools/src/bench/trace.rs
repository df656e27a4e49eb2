//! A benchmark run as a Chrome trace-event file (the JSON object format,
//! which Perfetto and chrome://tracing open): one process per group
//! (dataset), per scenario one track of CPU frames and one of GPU passes,
//! one slice per pass per frame.
//!
//! Timestamp queries give each pass's duration, not where it sat on the
//! GPU's clock, so a frame's passes are laid end to end from the moment the
//! CPU started the frame; the slices' lengths are measured, their starts
//! are that approximation.

use serde::Serialize;
use serde_json::json;

use super::json::BenchFile;

#[derive(Serialize)]
struct Event {
    name: String,
    cat: &'static str,
    ph: &'static str,
    /// Microseconds.
    ts: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    dur: Option<f64>,
    pid: usize,
    tid: usize,
    args: serde_json::Value,
}

/// The trace-event JSON of a run.
pub fn trace_json(b: &BenchFile) -> serde_json::Value {
    let mut events = Vec::new();
    let meta = |name: &str, pid: usize, tid: usize, value: String| Event {
        name: name.into(),
        cat: "__metadata",
        ph: "M",
        ts: 0.0,
        dur: None,
        pid,
        tid,
        args: json!({ "name": value }),
    };
    for (g, group) in b.groups.iter().enumerate() {
        let pid = g + 1;
        events.push(meta("process_name", pid, 0, format!("{} ({})", group.dataset, group.members.join(" | "))));
        for (k, res) in group.results.iter().enumerate() {
            let (cpu_tid, gpu_tid) = (2 * k + 1, 2 * k + 2);
            events.push(meta("thread_name", pid, cpu_tid, format!("{}: CPU frame", res.scenario)));
            events.push(meta("thread_name", pid, gpu_tid, format!("{}: GPU passes", res.scenario)));
            for f in &res.frames {
                let ts = f.start_ms * 1e3;
                events.push(Event {
                    name: "frame".into(),
                    cat: "cpu",
                    ph: "X",
                    ts,
                    dur: Some(f.cpu_ms * 1e3),
                    pid,
                    tid: cpu_tid,
                    args: json!({ "scenario": res.scenario, "frame": f.index, "nonfinite": f.nonfinite }),
                });
                let mut t = ts;
                for pass in &res.passes {
                    let Some(&ms) = f.gpu_ms.get(pass) else { continue };
                    events.push(Event {
                        name: pass.clone(),
                        cat: "gpu",
                        ph: "X",
                        ts: t,
                        dur: Some(ms * 1e3),
                        pid,
                        tid: gpu_tid,
                        args: json!({ "scenario": res.scenario, "frame": f.index, "ms": ms }),
                    });
                    t += ms * 1e3;
                }
            }
        }
    }
    json!({
        "traceEvents": events,
        "displayTimeUnit": "ms",
        "otherData": {
            "schema": b.schema,
            "git_commit": b.git_commit,
            "device": b.device.identity(),
            "note": "GPU pass durations are measured; their starts are laid end to end from the frame's CPU start",
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::json::tests_support::tiny_file;

    #[test]
    fn one_slice_per_pass_per_frame_laid_end_to_end() {
        let b = tiny_file();
        let t = trace_json(&b);
        let events = t["traceEvents"].as_array().unwrap();
        let gpu: Vec<&serde_json::Value> = events.iter().filter(|e| e["cat"] == "gpu").collect();
        let frames: usize = b.groups[0].results.iter().map(|r| r.frames.len() * r.passes.len()).sum();
        assert_eq!(gpu.len(), frames);
        let first: Vec<&serde_json::Value> = gpu.iter().copied().filter(|e| e["args"]["frame"] == 0).take(2).collect();
        let end = first[0]["ts"].as_f64().unwrap() + first[0]["dur"].as_f64().unwrap();
        assert!((first[1]["ts"].as_f64().unwrap() - end).abs() < 1e-9);
        assert_eq!(events.iter().filter(|e| e["ph"] == "X" && e["cat"] == "cpu").count(), 2 * b.groups[0].rounds);
        assert!(events.iter().any(|e| e["name"] == "thread_name" && e["args"]["name"] == "plain: GPU passes"));
    }
}
