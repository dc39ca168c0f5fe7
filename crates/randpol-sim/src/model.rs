//! The simulated robot's MuJoCo model: the project's Go2 MJCF as training
//! uses it, plus the IMU sensors and the payload, at a 1 ms step (or the
//! options' `physics_step_ms`), with the ground friction of the options.
//!
//! Contacts, solver, integrator and joint dynamics are the training
//! model's own; only the step changes, because a motor controller and a
//! 1 kHz bridge see the robot every millisecond. The step is not a detail:
//! the same policy walks about 0.15 m/s faster at 1 ms than at training's
//! 5 ms (docs/deploy.md, "Physics step").

use randpol_go2::mujoco_rs::prelude::*;
use randpol_go2::{GO2_XML, Go2Model, names};

use crate::options::{SimOptions, Terrain};

/// The default physics step (ms): one per `LowState`, as unitree_mujoco's
/// bridge publishes at 1 kHz.
pub const DEFAULT_PHYSICS_STEP_MS: u32 = 1;

/// Name of the payload body (present only with a payload).
pub const PAYLOAD_BODY: &str = "payload";

/// The IMU sensors, on the `imu` site (mounted on the base without
/// rotation), named as unitree_mujoco names its own. The framequat and
/// gyro give the IMU's orientation and body-frame rate, the accelerometer
/// its specific force (+9.81 up at rest), framepos/framelinvel the site's
/// world position and velocity for `SportModeState`.
const SENSORS: &str = r#"
  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
    <framepos name="frame_pos" objtype="site" objname="imu"/>
    <framelinvel name="frame_vel" objtype="site" objname="imu"/>
  </sensor>
"#;

/// Where each IMU sensor's values start in `sensordata`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct SensorAdr {
    pub(crate) quat: usize,
    pub(crate) gyro: usize,
    pub(crate) acc: usize,
    pub(crate) pos: usize,
    pub(crate) vel: usize,
}

impl SensorAdr {
    fn resolve(model: &MjModel) -> Result<Self, String> {
        let adr = |name: &str| {
            model
                .name_to_id(MjtObjBase::mjOBJ_SENSOR, name)
                .and_then(|id| usize::try_from(model.sensor_adr()[id]).ok())
                .ok_or_else(|| format!("sim model: no sensor named '{name}'"))
        };
        Ok(Self {
            quat: adr("imu_quat")?,
            gyro: adr("imu_gyro")?,
            acc: adr("imu_acc")?,
            pos: adr("frame_pos")?,
            vel: adr("frame_vel")?,
        })
    }
}

/// The compiled model of `opts` and its sensor addresses.
pub(crate) fn build(opts: &SimOptions) -> Result<(Go2Model, SensorAdr), String> {
    opts.validate()?;
    match opts.terrain {
        Terrain::Flat => {}
    }
    let xml = sim_xml(opts)?;
    let mut go2 = Go2Model::from_xml_str(&xml)?;
    go2.model.opt_mut().timestep = f64::from(opts.physics_step_ms) * 1e-3;
    if let Some(f) = opts.friction {
        // Robot geoms carry priority 1, so their friction is the contact's;
        // the floor is set too so that the value holds whatever the mixing
        // rule (as training's friction randomization does).
        for g in go2.model.geom_friction_mut() {
            g[0] = f;
        }
    }
    let sensors = SensorAdr::resolve(&go2.model)?;
    Ok((go2, sensors))
}

/// The MJCF text of `opts`: [`GO2_XML`] with the IMU sensors and, with a
/// payload, a point mass welded to the base.
pub fn sim_xml(opts: &SimOptions) -> Result<String, String> {
    let mut xml = GO2_XML.to_string();
    let end = xml
        .rfind("</mujoco>")
        .ok_or("sim model: the Go2 MJCF has no closing </mujoco>")?;
    xml.insert_str(end, SENSORS);
    let p = opts.payload;
    if p.mass > 0.0 {
        // The offset is from the base's center of mass, which only the
        // compiled model knows (its inertial frame).
        let plain = Go2Model::load()?;
        let com = plain.model.body_ipos()[plain.ids.base_body];
        let pos = [0, 1, 2].map(|k| com[k] + p.offset[k]);
        const ANCHOR: &str = r#"<freejoint name="root"/>"#;
        let at = xml
            .find(ANCHOR)
            .ok_or("sim model: the Go2 MJCF's base has no freejoint 'root'")?
            + ANCHOR.len();
        // A point mass has no inertia about its own center; MuJoCo only
        // asks that a body with joints has some, and this one is welded.
        xml.insert_str(
            at,
            &format!(
                r#"
      <body name="{PAYLOAD_BODY}" pos="{} {} {}">
        <inertial mass="{}" pos="0 0 0" diaginertia="0 0 0"/>
      </body>"#,
                pos[0], pos[1], pos[2], p.mass
            ),
        );
    }
    debug_assert!(xml.contains(names::IMU_SITE));
    Ok(xml)
}
