//! The path rule (segment rasterisation, and routes round land) and the Mission state machine that people
//! and planners both drive, so that the budget and the records never differ between them.

mod mission;
mod route;
mod segment;
mod vehicle;

pub use mission::{HUMAN_RULES, Mission, MissionConfig, MissionView, Reveal, newly_revealed};
pub use route::{
    Chart, Routes, along_m, nearest_water, out_of_metres, reach, reachable_from, reachable_water,
    turns, within,
};
pub use segment::segment;
pub(crate) use vehicle::outside_area;
pub use vehicle::{Bins, Fix, Logged, VehicleMission};
