//! Thin pyo3 layer over `bbmpc-core`: converts arguments, calls the core, converts back.
//! All logic and its tests live in the core crate; this module is tested through pytest.

mod controller;
mod errors;
mod functions;
mod sim;
mod transition;
mod vehicle;

use pyo3::prelude::*;

#[pymodule]
fn _bbmpc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("BbmpcError", m.py().get_type::<errors::BbmpcError>())?;
    m.add_class::<vehicle::Vehicle>()?;
    m.add_class::<transition::RateLimitedTransition>()?;
    m.add_class::<transition::SecondOrderTransition>()?;
    m.add_class::<transition::RegressionTransition>()?;
    m.add_class::<transition::OnlineTransition>()?;
    m.add_class::<functions::AxisPlan>()?;
    m.add_class::<controller::Command>()?;
    m.add_class::<controller::Controller>()?;
    m.add_class::<sim::Pid>()?;
    m.add_function(wrap_pyfunction!(controller::default_config, m)?)?;
    m.add_function(wrap_pyfunction!(functions::predict, m)?)?;
    m.add_function(wrap_pyfunction!(functions::plan_axis, m)?)?;
    m.add_function(wrap_pyfunction!(functions::min_effort_tilt, m)?)?;
    m.add_function(wrap_pyfunction!(functions::propagate, m)?)?;
    m.add_function(wrap_pyfunction!(functions::_bench_update, m)?)?;
    m.add_function(wrap_pyfunction!(sim::_fly, m)?)?;
    m.add_function(wrap_pyfunction!(sim::_normals, m)?)?;
    m.add_function(wrap_pyfunction!(sim::_rest_overshoot_bound, m)?)?;
    m.add_function(wrap_pyfunction!(sim::_campaign_summary, m)?)?;
    m.add_function(wrap_pyfunction!(sim::_tilt_second_order, m)?)?;
    m.add_function(wrap_pyfunction!(sim::_tilt_first_order, m)?)?;
    Ok(())
}
