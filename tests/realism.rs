//! Believable walkers (issue 13): the endless street measured the way `report realism`
//! measures it, from the walkers the world plays (an oracle that shares nothing with pairing
//! or velocity adaptation), against bounds the old random pairing broke.
//!
//! Before least-cost pairing and steady headways, this measurement (a 160 m band, 90 s) gave
//! the street an 8 s median of 1.198 and a 30 s median of 1.586; now 1.049 and 1.156. The
//! bounds are regression bounds that leave room for a smaller sample's noise, not for the old
//! behaviour; issue 13's targets (8 s ≤ 1.05, 30 s ≤ 1.15) are measured by `report realism`
//! on its larger sample.

use std::sync::Arc;

use crowdpatch::report::{RealismOptions, street_row};
use crowdpatch::template::DataSet;

#[test]
fn street_walkers_go_straight_on_at_pedestrian_speeds() {
    let data = Arc::new(DataSet::embedded().expect("embedded data"));
    let opts = RealismOptions { seconds: 90.0, street_half_band: 80.0, ..RealismOptions::default() };
    let row = street_row(&data, &opts).expect("the street plays");
    let s8 = row.straightness_8s.median.expect("8 s windows measured");
    let s30 = row.straightness_30s.median.expect("30 s windows measured");
    let speed = row.speed.median.expect("speeds measured");
    assert!(row.straightness_8s.count > 1000, "{} windows", row.straightness_8s.count);
    assert!(s8 <= 1.08, "8 s straightness median {s8:.3} (real pedestrians 1.01)");
    assert!(s30 <= 1.25, "30 s straightness median {s30:.3}");
    // Walking slowly instead of detouring must not make walkers slower than real ones.
    assert!((1.05..=1.47).contains(&speed), "median speed {speed:.2} m/s (real 1.05–1.47)");
    assert!(row.nearest.p01.expect("neighbours measured") >= 0.6, "two radii apart");
}
