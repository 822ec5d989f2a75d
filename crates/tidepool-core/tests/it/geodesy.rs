//! A grid's local metric against an independent geodesic: Karney's WGS84 algorithms
//! (geographiclib-rs). Metres per degree are the geodesic length of a short step, divided
//! by the step.

use geographiclib_rs::{Geodesic, InverseGeodesic};
use tidepool_core::grid::Metric;

#[test]
fn the_local_metric_equals_wgs84_geodesic_lengths_of_short_steps() {
    let g = Geodesic::wgs84();
    let h = 1e-3;
    for lat in [-70.0, -34.0, -0.5, 0.0, 12.3, 34.086, 49.0, 60.0, 80.0] {
        let m = Metric::wgs84_at(lat).unwrap();
        let north: f64 = g.inverse(lat - h / 2.0, 10.0, lat + h / 2.0, 10.0);
        let east: f64 = g.inverse(lat, 10.0 - h / 2.0, lat, 10.0 + h / 2.0);
        assert!(
            (north / h / m.lat_deg_m - 1.0).abs() < 1e-8,
            "lat {lat}: {} vs {}",
            north / h,
            m.lat_deg_m
        );
        assert!(
            (east / h / m.lon_deg_m - 1.0).abs() < 1e-8,
            "lat {lat}: {} vs {}",
            east / h,
            m.lon_deg_m
        );
    }
}
