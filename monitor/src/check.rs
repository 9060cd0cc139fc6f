//! Validation of received samples against the scenario's robot model, for any joint
//! count: the joint count is fixed at compile time inside [`ModelCheck`] (through
//! [`robot::DofVisitor`]) and hidden behind the object-safe [`SampleCheck`].

use contract::wire::{CommandSample, Expect, MAX_JOINTS, Ranges, Reject, StateSample, TelemetrySample};
use robot::{Chain, DofVisitor, Model};

/// Position margin beyond the model's joint limits that the monitor still accepts (rad):
/// twice what the controller and the hardware accept (0.2 rad), because the monitor
/// observes and must not discard a state the loop itself used.
pub const POSITION_MARGIN_RAD: f64 = 0.4;
/// Speeds up to this multiple of the model's velocity limits are accepted (the loop: 3).
pub const SPEED_FACTOR: f64 = 6.0;

/// Checks a received sample against the contract (header, finiteness, ranges).
///
/// Implementations never panic, whatever the bytes of the sample.
pub trait SampleCheck: Send {
    /// What every header must carry (model hash, joint count).
    fn expect(&self) -> Expect;
    /// Joint count of the model.
    fn joints(&self) -> usize {
        self.expect().n_joints as usize
    }
    /// Joint names, for views.
    fn joint_names(&self) -> &[String];
    /// Full check of a state sample.
    fn state(&self, s: &StateSample) -> Result<(), Reject>;
    /// Full check of a command sample.
    fn command(&self, s: &CommandSample) -> Result<(), Reject>;
    /// Full check of a telemetry sample: the contract's check, plus finiteness of the
    /// numbers the monitor aggregates (`tracking_error_m`, `force`, `t_s`, `rate_hz`).
    fn telemetry(&self, s: &TelemetrySample) -> Result<(), Reject> {
        s.validate(&self.expect())?;
        if !s.tracking_error_m.is_finite() {
            return Err(Reject::NonFinite { field: "tracking_error_m", index: 0 });
        }
        if let Some(index) = s.force.iter().position(|x| !x.is_finite()) {
            return Err(Reject::NonFinite { field: "force", index });
        }
        if !s.t_s.is_finite() {
            return Err(Reject::NonFinite { field: "t_s", index: 0 });
        }
        if !s.rate_hz.is_finite() {
            return Err(Reject::NonFinite { field: "rate_hz", index: 0 });
        }
        Ok(())
    }
}

/// [`SampleCheck`] for a model of `N` joints.
#[derive(Clone, Debug)]
pub struct ModelCheck<const N: usize> {
    expect: Expect,
    ranges: Ranges<N>,
    names: Vec<String>,
}

impl<const N: usize> ModelCheck<N> {
    /// Checks against `model`; with `limits_lifted`, joint positions are only bounded by
    /// +/- 4 pi (the run was started with the position limits lifted).
    pub fn new(model: &Model<N>, limits_lifted: bool) -> Self {
        let ranges = if limits_lifted {
            Ranges::from_model(&model.without_position_limits(), POSITION_MARGIN_RAD, SPEED_FACTOR)
        } else {
            Ranges::from_model(model, POSITION_MARGIN_RAD, SPEED_FACTOR)
        };
        ModelCheck {
            expect: Expect::for_model(model),
            ranges,
            names: model.joints.iter().map(|j| j.name.clone()).collect(),
        }
    }
}

impl<const N: usize> SampleCheck for ModelCheck<N> {
    fn expect(&self) -> Expect {
        self.expect
    }
    fn joint_names(&self) -> &[String] {
        &self.names
    }
    fn state(&self, s: &StateSample) -> Result<(), Reject> {
        s.validate(&self.expect, &self.ranges)
    }
    fn command(&self, s: &CommandSample) -> Result<(), Reject> {
        s.validate(&self.expect, &self.ranges)
    }
}

struct Build {
    limits_lifted: bool,
}

impl DofVisitor for Build {
    type Output = Box<dyn SampleCheck>;
    fn visit<const N: usize>(self, model: Model<N>) -> Box<dyn SampleCheck> {
        Box::new(ModelCheck::<N>::new(&model, self.limits_lifted))
    }
}

/// A checker for a chain of any supported joint count (1 to [`MAX_JOINTS`]).
pub fn checker_for_chain(chain: Chain, limits_lifted: bool) -> Result<Box<dyn SampleCheck>, crate::MonitorError> {
    if chain.dof() > MAX_JOINTS {
        return Err(crate::MonitorError::TooManyJoints { dof: chain.dof(), max: MAX_JOINTS });
    }
    Ok(robot::dispatch(chain, Build { limits_lifted })?)
}
