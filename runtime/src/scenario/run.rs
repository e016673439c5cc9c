//! The closed loop, stepped: every servo period Primitive sends the points that
//! are due, the plant's sensors give a joint sample, the [`ServoLevel`] runs one
//! cycle, and the plant integrates the command over the period.
//!
//! Scenario events are applied at the first cycle at or after their time: law
//! swaps are requested 50 cycles ahead (compiled at once, so runs repeat exactly)
//! to take over at the event's cycle; payloads rebuild the plant with the payload
//! attached (the world model is not told); faults corrupt the sample, the command
//! or the law text. After a feedback fault ends, Primitive clears the latched
//! servo error, as it would once it has reacted.
//!
//! The sensed joint torque τ_θ is the torque applied in the previous cycle, and
//! the force/torque sensor reports the force the arm exerts on the environment
//! (minus the plant's contact force), the sign the force laws are written for.

use super::log::{Log, Row};
use super::primitive::{Change, LawSpace, Primitive};
use super::spec::{Action, Profile, Scenario};
use super::summary::{self, EventRecord, ForceTarget, Summary, SwapRecord};
use super::trajectory::Trajectory;
use crate::interfaces::{Cz, OpAlgorithm, OperatorCommand, OperatorData, Source};
use crate::servo::{Backend, Event, ServoConfig, ServoLevel};
use crate::sim::{Plant, Push};
use crate::status::Status;
use crate::world_model::feed::Sample;
use crate::world_model::Robot;
use servolaw_compiler::pipeline::{compile, Compiled, Options, Sources};
use servolaw_lang::ast::SpaceSpec;

/// Choices made outside the scenario file (the command line).
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Replaces the scenario's law (a name or a path).
    pub law: Option<String>,
    /// Replaces the scenario's robot.
    pub robot: Option<String>,
    /// Replaces the scenario's duration (s).
    pub duration: Option<f64>,
    /// Runs laws in the interpreter instead of the JIT.
    pub interpreter: bool,
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// Every cycle.
    pub log: Log,
    /// The numbers.
    pub summary: Summary,
    /// Cycle of each law swap, with its record.
    pub swap_cycles: Vec<(usize, SwapRecord)>,
    /// First cycle in which a reflex law's limit |τ_θ| ≥ L was reached.
    pub reflex_cycle: Option<usize>,
}

/// A law compiled here for its op report, its space and its `L` parameter.
fn compile_law(name: &str, text: &str, n: usize) -> Result<Compiled, String> {
    let src = Sources::new(name, text, servolaw_stdlib::SOURCES);
    let mut opts = Options::default();
    opts.sizes.insert("n".into(), n);
    compile(&src, &opts).map_err(|d| {
        let text = servolaw_lang::render::human(&src.map, &d, false);
        format!("law `{name}` does not compile:\n{text}")
    })
}

fn law_space(c: &Compiled) -> Result<LawSpace, String> {
    match c.law.space {
        SpaceSpec::Motor => Ok(LawSpace::Motor),
        SpaceSpec::Joint => Ok(LawSpace::Joint),
        SpaceSpec::World { task_frame: false } => Ok(LawSpace::World),
        _ => Err(format!(
            "law `{}`: `sim` runs motor, joint and world-space laws",
            c.law.name
        )),
    }
}

/// The reflex limit L of a law, if it declares one.
fn reflex_limit(c: &Compiled) -> Option<Vec<f64>> {
    c.law
        .ports
        .iter()
        .find(|p| p.name == "L" && p.class == servolaw_lang::ast::PortClass::Param)
        .and_then(|p| p.value.clone())
}

/// Servo settings for the scenario.
fn servo_config(sc: &Scenario, robot: &Robot, opts: &RunOptions) -> Result<ServoConfig, String> {
    let mut cfg = ServoConfig::new(robot.clone());
    cfg.rate_hz = sc.rate_hz;
    cfg.interpolation = crate::planning::Interpolation::CubicHermite;
    cfg.backend = if opts.interpreter {
        Backend::Interp
    } else {
        Backend::Jit
    };
    if let Some(l) = &sc.law.torque_limit {
        cfg.torque_limit = l.expand(robot.n(), "torque_limit")?;
    }
    if let Some(m) = sc.law.model_every {
        cfg.model_every = m.max(1);
    }
    if let Some(b) = sc.law.blend_cycles {
        cfg.blend_cycles = b.min(10_000);
    }
    cfg.obstacles = sc.environment.obstacles_for(robot, &sc.robot.q0)?;
    Ok(cfg)
}

/// Checks the numbers a run cannot do without.
fn check(sc: &Scenario, robot: &Robot, duration: f64) -> Result<(), String> {
    if !(duration.is_finite() && duration > 0.0 && duration <= 3600.0) {
        return Err(format!("duration {duration} s must be in (0, 3600]"));
    }
    if !(sc.rate_hz.is_finite() && (10.0..=100_000.0).contains(&sc.rate_hz)) {
        return Err(format!("rate_hz {} must be in [10, 100000]", sc.rate_hz));
    }
    let n = robot.n();
    if sc.robot.q0.len() != n || sc.robot.qd0.as_ref().is_some_and(|v| v.len() != n) {
        return Err(format!(
            "robot.q0 and robot.qd0 need {n} values for `{}`",
            robot.name
        ));
    }
    if sc.events.iter().any(|e| !e.t.is_finite() || e.t < 0.0) {
        return Err("every event needs a finite time t ≥ 0".into());
    }
    Ok(())
}

/// Runs scenario `sc` with `opts`, calling `progress(cycle, cycles)` now and then.
pub fn run(
    sc: &Scenario,
    opts: &RunOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RunResult, String> {
    let robot_spec = opts.robot.clone().unwrap_or_else(|| sc.robot.model.clone());
    let mut robot = Robot::builtin_or_load(&robot_spec).map_err(|e| e.to_string())?;
    if let Some(g) = sc.robot.gravity {
        robot.gravity = nalgebra::Vector3::from(g);
    }
    sc.plant.motor_model(&mut robot)?;
    let duration = opts.duration.unwrap_or(sc.duration);
    check(sc, &robot, duration)?;
    let (law_name, law_text) =
        super::scenario_law(sc, opts.law.as_deref().unwrap_or(&sc.law.name))?;
    let compiled = compile_law(&law_name, &law_text, robot.n())?;
    let space = law_space(&compiled)?;
    let servo = ServoLevel::new(servo_config(sc, &robot, opts)?, &law_name, &law_text)?;
    let q0 = sc.robot.q0.clone();
    let mut primitive = Primitive::new(sc, &robot, space, servo.dim(), &law_name, &q0)?;
    for e in &sc.events {
        let change = match &e.action {
            Action::Swap { law, gains } => {
                Change::Law(super::scenario_law(sc, law)?.0, gains.clone())
            }
            Action::Gains { gains } => Change::Gains(gains.clone()),
            Action::Selection { s, sp, fd } => Change::Selection(s.clone(), sp.clone(), fd.clone()),
            _ => continue,
        };
        primitive.schedule(e.t, change);
    }
    let mut lp = Loop::new(sc, robot, servo, primitive, &law_name, duration)?;
    lp.limit = reflex_limit(&compiled);
    if let Some(op) = &sc.operator {
        lp.operator = Some(operator(&mut lp.servo, op, &law_name)?);
    }
    let cycles = lp.cycles;
    for k in 0..cycles {
        if !lp.cycle(k)? {
            break;
        }
        if k % 200 == 0 {
            progress(k, cycles);
        }
    }
    progress(cycles, cycles);
    let ops = serde_json::to_value(compiled.report.total).ok();
    Ok(lp.finish(sc, &law_name, ops))
}

/// The state of a run between cycles.
struct Loop {
    scenario: Scenario,
    robot: Robot,
    servo: ServoLevel,
    primitive: Primitive,
    plant: Plant,
    plant_opts: crate::sim::PlantOptions,
    dt: f64,
    cycles: u64,
    events: Vec<(u64, Action)>,
    next_event: usize,
    swap_requests: Vec<(u64, String, String)>,
    log: Log,
    records: Vec<EventRecord>,
    swaps: Vec<(usize, SwapRecord)>,
    cycle_ns: Vec<u64>,
    tau_applied: Vec<f64>,
    nan_until: f64,
    stale_until: f64,
    clear_at: Option<f64>,
    last_q: Vec<f64>,
    last_qd: Vec<f64>,
    last_status: Option<Status>,
    limit: Option<Vec<f64>>,
    reflex_cycle: Option<usize>,
    sink: Vec<Event>,
    /// The operator's recorded path (offsets in the law's space), if any.
    operator: Option<Trajectory>,
}

impl Loop {
    fn new(
        sc: &Scenario,
        robot: Robot,
        servo: ServoLevel,
        primitive: Primitive,
        law: &str,
        duration: f64,
    ) -> Result<Self, String> {
        let dt = 1.0 / sc.rate_hz;
        let pushes = sc
            .events
            .iter()
            .filter_map(|e| match &e.action {
                Action::Push { force, duration } => Some(Push {
                    force: *force,
                    start: e.t,
                    end: e.t + duration,
                }),
                _ => None,
            })
            .collect();
        let mut plant_opts = sc.plant.options(&sc.environment, pushes);
        if let (true, Some(wall)) = (sc.environment.relative, plant_opts.contact.as_mut()) {
            let p0 = crate::world_model::Dynamics::new(&robot)
                .forward_kinematics(&sc.robot.q0)
                .map_err(|e| format!("initial pose: {e}"))?
                .p;
            let n = nalgebra::Vector3::from(wall.normal);
            let n = n
                .try_normalize(1e-12)
                .ok_or("environment.wall.normal is zero")?;
            wall.offset += n.dot(&p0);
        }
        let mut plant =
            Plant::new(&robot, plant_opts.clone()).map_err(|e| format!("plant: {e}"))?;
        let n = robot.n();
        let qd0 = sc.robot.qd0.clone().unwrap_or_else(|| vec![0.0; n]);
        plant
            .set_state(&sc.robot.q0, &qd0)
            .map_err(|e| format!("initial state: {e}"))?;
        let cycle_of = |t: f64| (t / dt - 1e-6).ceil().max(0.0) as u64;
        let mut events: Vec<(u64, Action)> = sc
            .events
            .iter()
            .map(|e| (cycle_of(e.t), e.action.clone()))
            .collect();
        events.sort_by_key(|e| e.0);
        let swap_requests = events
            .iter()
            .filter_map(|(c, a)| match a {
                Action::Swap { law, .. } => Some((*c, law.clone(), String::new())),
                Action::BadLaw { text } => Some((
                    *c,
                    "broken".into(),
                    text.clone().unwrap_or_else(|| BROKEN.into()),
                )),
                _ => None,
            })
            .collect();
        let mut log = Log {
            n,
            ref_dim: if primitive.joint_path() { n } else { 3 },
            ..Log::default()
        };
        log.law_index(law);
        let cycles = (duration / dt).round().max(1.0) as u64;
        Ok(Loop {
            servo,
            primitive,
            plant,
            plant_opts,
            dt,
            cycles,
            events,
            next_event: 0,
            swap_requests,
            log,
            records: Vec::new(),
            swaps: Vec::new(),
            cycle_ns: Vec::with_capacity(cycles as usize),
            tau_applied: vec![0.0; n],
            nan_until: f64::NEG_INFINITY,
            stale_until: f64::NEG_INFINITY,
            clear_at: None,
            last_q: sc.robot.q0.clone(),
            last_qd: qd0,
            last_status: None,
            limit: None,
            reflex_cycle: None,
            sink: Vec::new(),
            operator: None,
            scenario: sc.clone(),
            robot,
        })
    }

    fn note(&mut self, t: f64, kind: &str, detail: impl Into<String>) {
        self.records.push(EventRecord {
            t,
            kind: kind.into(),
            detail: detail.into(),
        });
    }

    /// One cycle; false when the run has to stop (the plant diverged).
    fn cycle(&mut self, k: u64) -> Result<bool, String> {
        let t = k as f64 * self.dt;
        self.apply_events(k, t)?;
        self.send_points(t)?;
        // After the points: a refused law's Cmd_error then shows this very cycle
        // (the next accepted point clears it, as the servo level defines).
        self.request_swaps(k, t)?;
        if self.clear_at.is_some_and(|c| t >= c) {
            self.clear_at = None;
            self.servo.clear_servo_error();
            self.note(t, "clear", "Primitive cleared the servo error");
        }
        self.operator_data(t);
        let (q, qd) = self.sensed(t);
        let fresh = t >= self.stale_until;
        let w = self.plant.wrench();
        let sample = Sample {
            q: &q,
            qd: &qd,
            wrench: [-w[0], -w[1], -w[2], -w[3], -w[4], -w[5]],
            tau_theta: Some(&self.tau_applied),
            fresh,
        };
        let report = self.servo.step(t, &sample);
        let (tau, status, saturated) = (report.tau.to_vec(), report.status, report.saturated);
        let law = report.law.as_str().to_string();
        self.cycle_ns.push(report.cycle_ns);
        self.take_events(t, k as usize);
        self.mark_reflex(k as usize, &law);
        self.status_change(t, status);
        self.record(t, &tau, status, &law, saturated);
        self.tau_applied.copy_from_slice(&tau);
        if let Err(e) = self.plant.step(&tau, self.dt) {
            self.note(t, "plant", format!("the plant stopped: {e}"));
            return Ok(false);
        }
        Ok(true)
    }

    /// Hands this cycle's operator device data to the servo level.
    fn operator_data(&mut self, t: f64) {
        let Some(op) = &self.operator else { return };
        let s = op.eval(t);
        let data = OperatorData {
            f_o: vec![0.0; s.p.len()],
            z_o: s.p,
            z_o_dot: s.v,
            z_o_ddot: s.a,
        };
        if let Err(e) = self.servo.set_operator_data(&data) {
            self.note(t, "operator", format!("device data refused: {e}"));
        }
    }

    /// The joint sample, corrupted while a feedback fault lasts.
    fn sensed(&mut self, t: f64) -> (Vec<f64>, Vec<f64>) {
        if t < self.stale_until {
            return (self.last_q.clone(), self.last_qd.clone());
        }
        let mut q = self.plant.measured_q().to_vec();
        let qd = self.plant.measured_qd().to_vec();
        self.last_q.clone_from(&q);
        self.last_qd.clone_from(&qd);
        if t < self.nan_until {
            q[0] = f64::NAN;
        }
        (q, qd)
    }

    /// Asks for each law swap 50 cycles before its time and waits for the compile.
    fn request_swaps(&mut self, k: u64, t: f64) -> Result<(), String> {
        let due: Vec<_> = self
            .swap_requests
            .iter()
            .filter(|(c, name, text)| {
                // A broken law is sent at its own time: its failure is the event.
                let ahead = if text.is_empty() || name != "broken" {
                    SWAP_AHEAD
                } else {
                    0
                };
                c.saturating_sub(ahead) == k
            })
            .cloned()
            .collect();
        for (at, name, text) in due {
            let (name, text) = if text.is_empty() {
                super::scenario_law(&self.scenario, &name)?
            } else {
                (name, text)
            };
            self.servo.request_swap(&name, &text, at);
            self.servo.wait_compiled();
            self.note(t, "swap_request", format!("{name} asked for cycle {at}"));
        }
        Ok(())
    }

    fn apply_events(&mut self, k: u64, t: f64) -> Result<(), String> {
        while let Some((c, a)) = self.events.get(self.next_event).cloned() {
            if c > k {
                break;
            }
            self.next_event += 1;
            self.apply(t, a)?;
        }
        Ok(())
    }

    fn apply(&mut self, t: f64, a: Action) -> Result<(), String> {
        match a {
            Action::Swap { law, .. } => {
                self.note(t, "swap", format!("points from t_p = {t:.3} s name {law}"));
            }
            Action::Gains { gains } => {
                let names: Vec<&String> = gains.keys().collect();
                self.note(t, "gains", format!("{names:?} from t_p = {t:.3} s"));
            }
            Action::Selection { .. } => self.note(t, "selection", "S, S′ or f_d changed"),
            Action::Payload { mass, com, inertia } => self.add_payload(t, mass, com, inertia)?,
            Action::Push { force, duration } => {
                self.note(t, "push", format!("{force:?} N for {duration} s"));
            }
            Action::NanFeedback { duration } => {
                self.nan_until = t + duration;
                self.clear_at = Some(t + duration + self.dt);
                self.note(t, "nan_feedback", format!("q[0] is NaN for {duration} s"));
            }
            Action::StaleFeedback { duration } => {
                self.stale_until = t + duration;
                self.clear_at = Some(t + duration + self.dt);
                self.note(
                    t,
                    "stale_feedback",
                    format!("no fresh sample for {duration} s"),
                );
            }
            Action::MalformedCommand => {
                let mut cmd = self.primitive.next_command(&self.last_q)?;
                cmd.gains.Kp = Some(vec![1.0; 2]);
                let r = self.servo.submit(&cmd);
                self.note(t, "malformed_command", format!("Kp of 2 elements: {r:?}"));
            }
            Action::StopCommands => {
                self.primitive.stopped = true;
                self.note(t, "stop_commands", "Primitive stops sending points");
            }
            Action::BadLaw { .. } => {
                self.note(t, "bad_law", "a law that does not compile was sent")
            }
        }
        Ok(())
    }

    fn add_payload(
        &mut self,
        t: f64,
        mass: f64,
        com: [f64; 3],
        inertia: [f64; 6],
    ) -> Result<(), String> {
        let (q, qd) = (self.plant.q().to_vec(), self.plant.qd().to_vec());
        self.plant_opts.payload = Some(crate::sim::Payload { mass, com, inertia });
        // Pushes are timed on the plant clock, which restarts at zero.
        for push in &mut self.plant_opts.pushes {
            push.start -= t;
            push.end -= t;
        }
        self.plant = Plant::new(&self.robot, self.plant_opts.clone())
            .map_err(|e| format!("payload: {e}"))?;
        self.plant
            .set_state(&q, &qd)
            .map_err(|e| format!("payload: {e}"))?;
        self.note(t, "payload", format!("{mass} kg attached at the flange"));
        Ok(())
    }

    /// Sends every point due by `t`; a refused point is an event.
    fn send_points(&mut self, t: f64) -> Result<(), String> {
        while let Some(tp) = self.primitive.due(t) {
            let cmd = self.primitive.next_command(&self.last_q)?;
            if let Err(r) = self.servo.submit(&cmd) {
                self.note(t, "refused", format!("point for t_p = {tp:.3}: {r}"));
            }
        }
        Ok(())
    }

    fn take_events(&mut self, t: f64, k: usize) {
        self.servo.flush_events(&mut self.sink);
        for e in std::mem::take(&mut self.sink) {
            match e {
                Event::Swapped(s) => {
                    let rec = SwapRecord {
                        t,
                        from: s.from.to_string(),
                        to: s.to.to_string(),
                        bump: s.bump,
                    };
                    self.swaps.push((k, rec));
                }
                Event::CompileFailed { name, message } => {
                    let first = message.lines().next().unwrap_or("").to_string();
                    self.note(t, "compile_failed", format!("{name}: {first}"));
                }
                Event::Rejected(r) => self.note(t, "rejected", format!("{r:?}")),
                Event::ServoError { reason, .. } => self.note(t, "servo_error", reason.to_string()),
                Event::Compiled { law, at_cycle } => {
                    self.note(t, "compiled", format!("{law} staged for cycle {at_cycle}"))
                }
                Event::Recording(_) => {}
            }
        }
    }

    /// Marks the first cycle a law with a limit L sees |τ_θ,i| ≥ L_i.
    fn mark_reflex(&mut self, k: usize, law: &str) {
        let Some(l) = &self.limit else { return };
        if self.reflex_cycle.is_some() || law != self.log.law_name(0) {
            return;
        }
        if self.tau_applied.iter().zip(l).any(|(t, l)| t.abs() >= *l) {
            self.reflex_cycle = Some(k);
            let t = k as f64 * self.dt;
            self.note(t, "reflex", "|τ_θ| reached L");
        }
    }

    /// Records a status change (other than between Executing and Ready_nxt_pt).
    fn status_change(&mut self, t: f64, s: Status) {
        let plain = |s: &Status| matches!(s, Status::Executing | Status::ReadyNxtPt);
        let changed = match &self.last_status {
            None => !plain(&s),
            Some(p) => p != &s && !(plain(p) && plain(&s)),
        };
        if changed {
            self.note(t, "status", s.to_string());
        }
        self.last_status = Some(s);
    }

    fn record(&mut self, t: f64, tau: &[f64], status: Status, law: &str, saturated: bool) {
        let law = self.log.law_index(law);
        let mut p_ref = self.primitive.reference_position(t);
        let joint = self.primitive.joint_path();
        let mut zd = self.primitive.reference(t).p.clone();
        if let Some(op) = &self.operator {
            // Shared rate: the servo follows z_d + ∫ż_o, the operator's offset.
            let o = op.eval(t).p;
            for (z, o) in zd.iter_mut().zip(&o) {
                *z += o;
            }
            if let (Some(p), false) = (p_ref.as_mut(), joint) {
                for (z, o) in p.iter_mut().zip(&o) {
                    *z += o;
                }
            }
        }
        let pose = self.plant.ee_pose();
        let p = [pose.p.x, pose.p.y, pose.p.z];
        let w = self.plant.wrench();
        self.log.rows.push(Row {
            t,
            q: self.plant.q().to_vec(),
            qd: self.plant.qd().to_vec(),
            z: if joint {
                self.plant.q().to_vec()
            } else {
                p.to_vec()
            },
            zd,
            tau: tau.to_vec(),
            tau_theta: self.tau_applied.clone(),
            force: [w[0], w[1], w[2]],
            p,
            p_ref,
            status,
            law,
            saturated,
        });
    }

    fn finish(self, sc: &Scenario, law: &str, ops: Option<serde_json::Value>) -> RunResult {
        let target = force_target(sc);
        let period_ns = (self.dt * 1e9) as u64;
        let (cycle_ns, misses) = summary::timing(self.cycle_ns, period_ns);
        let summary = Summary {
            scenario: sc.name.clone(),
            law: law.to_string(),
            robot: self.robot.name.clone(),
            duration_s: self.log.rows.len() as f64 * self.dt,
            cycles: self.log.rows.len() as u64,
            tracking: summary::tracking(&self.log, self.primitive.joint_path()),
            torque: summary::torque(&self.log),
            force: target.map(|t| summary::force(&self.log, t)),
            status_counts: summary::status_counts(&self.log),
            events: self.records,
            swaps: self.swaps.iter().map(|s| s.1.clone()).collect(),
            deadline_misses: misses,
            cycle_ns,
            ops,
        };
        RunResult {
            log: self.log,
            summary,
            swap_cycles: self.swaps,
            reflex_cycle: self.reflex_cycle,
        }
    }
}

/// Sets the operator's command (shared rate, Primitive's gains and law) and
/// returns the operator's path. Samples are offsets from the start in the law's space.
fn operator(
    servo: &mut ServoLevel,
    op: &super::spec::OperatorSpec,
    law: &str,
) -> Result<Trajectory, String> {
    let mode = match op.mode.as_str() {
        "shared_rate" => OpAlgorithm::SharedRate {
            gains_from: Source::Primitive,
        },
        other => {
            return Err(format!(
                "operator.mode `{other}`: `sim` plays back shared_rate"
            ))
        }
    };
    let dim = servo.dim();
    let c_o = if dim == 6 { Cz::World } else { Cz::Joint };
    let cmd = OperatorCommand {
        c_o,
        r_o: None,
        gains: Default::default(),
        s: None,
        sp: None,
        op_algorithm: mode,
        op_law: law.to_string(),
    };
    servo
        .set_operator(&cmd)
        .map_err(|e| format!("operator command refused: {e}"))?;
    let pts: Vec<(f64, Vec<f64>)> = op.samples.iter().map(|p| (p.t, p.z.clone())).collect();
    let tr = Trajectory::new(&pts, Profile::Quintic).map_err(|e| format!("operator: {e}"))?;
    if tr.dim() != dim {
        return Err(format!(
            "operator samples need {dim} values, have {}",
            tr.dim()
        ));
    }
    Ok(tr)
}

/// Swaps are requested this many cycles before they take over.
const SWAP_AHEAD: u64 = 50;

/// The law sent by a `bad_law` event without text: a shape error.
const BROKEN: &str = "law broken {\n    space joint;\n    rate 1 kHz;\n    in zd : vec[n];\n    feedback z : vec[3];\n    out tau_act : vec[n];\n    tau_act = zd - z;\n}\n";

/// The force a scenario regulates: f_d along the wall's normal, if both exist and
/// S selects a force axis.
fn force_target(sc: &Scenario) -> Option<ForceTarget> {
    let wall = sc.environment.wall.as_ref()?;
    let fd = sc.law.fd.as_ref()?.expand(6, "fd").ok()?;
    let norm = wall.normal.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm <= 0.0 {
        return None;
    }
    let n = wall.normal.map(|v| v / norm);
    // The arm pushes with f_d; the wall pushes back along its outward normal.
    let magnitude = -(0..3).map(|i| fd[i] * n[i]).sum::<f64>();
    (magnitude > 0.0).then_some(ForceTarget {
        normal: n,
        magnitude,
    })
}
