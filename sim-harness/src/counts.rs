//! Counter sets as one line of text: the non-zero `name count` pairs, the one format of the
//! fault summaries, the injected-fault line and the link's fault log.

use causal_probe_core::fault::FaultCounts;

/// The non-zero pairs as `name count`, joined by commas; `none` when every count is 0.
pub fn nonzero<'a, N: Into<u64> + Copy + 'a>(pairs: impl IntoIterator<Item = &'a (&'a str, N)>) -> String {
    let parts: Vec<String> = pairs
        .into_iter()
        .filter(|(_, v)| (*v).into() > 0)
        .map(|(n, v)| format!("{n} {}", (*v).into()))
        .collect();
    if parts.is_empty() { "none".into() } else { parts.join(", ") }
}

/// The core's fault counters as [`nonzero`] pairs.
pub fn faults_line(f: &FaultCounts) -> String {
    nonzero(f.named().iter())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_non_zero_counts_are_listed_and_all_zero_is_none() {
        assert_eq!(nonzero(&[("a", 0u32), ("b", 2)]), "b 2");
        assert_eq!(nonzero(&[("a", 0u64)]), "none");
        assert_eq!(faults_line(&FaultCounts::ZERO), "none");
    }
}
