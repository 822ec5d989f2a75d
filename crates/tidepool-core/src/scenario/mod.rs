//! Ground-truth scenarios (SPEC.md, "The 12 scenarios"): GP draws and Gaussian
//! mixtures, each reproducible from a seed, with bounded noise, scaled to 0..20.

mod gp_draw;
mod mixture;
mod post;
mod spec;

pub use gp_draw::{GpDrawSpec, GpSampler, PAPER_LOG_ELL_DEG, PAPER_LOG_SF2, PAPER_NOISE_FRAC};
pub use mixture::{Component, CountRange, Interval, MAX_COMPONENTS, MixtureSpec};
pub use post::{VALUE_MAX, VALUE_MIN, add_uniform_noise, scale_to_range};
pub use spec::{
    Family, GenerationInfo, MixtureOverrides, PAPER_PER_FAMILY, Scenario, ScenarioSpec,
    generate_scenario, generate_scenarios, paper_scenarios, paper_specs, study_specs,
};
