//! Plain-text tables of evaluation results.

use std::collections::BTreeMap;
use std::fmt::Write;

use beaconloc::pipeline::metrics::MethodEvaluation;

/// The accuracy table: one row per method, errors in metres.
pub fn accuracy(results: &BTreeMap<String, MethodEvaluation>) -> String {
    let mut s = String::new();
    let w = results.keys().map(|k| k.len()).max().unwrap_or(6).max(6);
    let _ = writeln!(
        s,
        "{:<w$} {:>6} {:>7} {:>7} {:>7} {:>7} {:>7} {:>6}",
        "method", "count", "mean", "median", "p90", "rmse", "max", "avail"
    );
    let _ = writeln!(s, "{}", "-".repeat(w + 56));
    for (m, r) in results {
        match &r.stats {
            Some(st) => {
                let _ = writeln!(
                    s,
                    "{:<w$} {:>6} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>5.0}%",
                    m,
                    st.count,
                    st.mean_m,
                    st.median_m,
                    st.p90_m,
                    st.rmse_m,
                    st.max_m,
                    r.availability * 100.0
                );
            }
            None => {
                let _ = writeln!(s, "{:<w$} {:>6}  (no estimate inside the truth's time span)", m, 0);
            }
        }
    }
    s
}

/// The same results as JSON (errors in metres).
pub fn accuracy_json(scenario: &str, results: &BTreeMap<String, MethodEvaluation>) -> serde_json::Value {
    let methods: serde_json::Map<String, serde_json::Value> = results
        .iter()
        .map(|(m, r)| {
            let v = match &r.stats {
                Some(st) => serde_json::json!({
                    "count": st.count, "estimates": r.estimates, "mean": st.mean_m, "median": st.median_m,
                    "p75": st.p75_m, "p90": st.p90_m, "rmse": st.rmse_m, "max": st.max_m,
                    "availability": r.availability,
                }),
                None => serde_json::json!({
                    "count": 0, "estimates": r.estimates, "mean": null, "median": null, "p75": null,
                    "p90": null, "rmse": null, "max": null, "availability": 0.0,
                }),
            };
            (m.clone(), v)
        })
        .collect();
    serde_json::json!({ "scenario": scenario, "unit": "m", "methods": methods })
}
