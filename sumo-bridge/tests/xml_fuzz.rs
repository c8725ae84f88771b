//! The XML readers on malformed input: errors, never panics.

use proptest::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;
use sumo_bridge::detectors::Detector;
use sumo_bridge::instant::read_instant_output;

const GOOD: &str = r#"<instantE1>
<instantOut id="bump_gate_in_0" time="2.67" state="enter" vehID="car.0" speed="2.21" length="4.50" type="car" gap="3.0"/>
<instantOut id="bump_gate_in_0" time="4.00" state="leave" vehID="car.0" speed="2.25" length="4.50" type="car" occupancy="1.3"/>
</instantE1>"#;

fn detectors() -> Vec<Detector> {
    vec![Detector {
        id: "bump_gate_in_0".into(),
        site: "gate".into(),
        lane: "in_0".into(),
        pos_m: 1.0,
    }]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_bytes_are_errors_not_panics(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let _ = read_instant_output(bytes.as_slice(), Path::new("x.xml"), &detectors(), &BTreeMap::new());
    }

    #[test]
    fn corrupted_output_is_an_error_or_fewer_crossings(index in 0usize..GOOD.len(), byte in any::<u8>(), cut in 0usize..GOOD.len()) {
        let mut bytes = GOOD.as_bytes().to_vec();
        bytes[index] = byte;
        if let Ok(c) = read_instant_output(bytes.as_slice(), Path::new("x.xml"), &detectors(), &BTreeMap::new()) {
            prop_assert!(c.len() <= 1);
        }
        let _ = read_instant_output(&GOOD.as_bytes()[..cut], Path::new("x.xml"), &detectors(), &BTreeMap::new());
    }
}
