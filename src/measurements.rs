//! Body measurements (the columns of the paper's Table 2) and the rest skeleton they imply.
//!
//! This is the contract shared by the avatar (which builds a mesh around the rest skeleton),
//! the procedural garments (cut and placed around the same skeleton) and retargeting
//! (which drives the same rest skeleton). Layout of every parametric body: feet on y = 0,
//! centred on x = z = 0, facing +Z, the person's left at +X (right-handed, Y up), metres.

use crate::skeleton::{Joint, JOINT_COUNT};
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Body measurements in metres. Girths are perimeters of horizontal cross-sections.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Measurements {
    /// Floor to top of the head.
    pub height: f32,
    /// Chest girth at [`Landmarks::chest_y`].
    pub chest: f32,
    /// Waist girth at [`Landmarks::waist_y`].
    pub waist: f32,
    /// Hip girth at [`Landmarks::hip_y`].
    pub hip: f32,
    /// Shoulder width: distance between the two shoulder joints.
    pub shoulder: f32,
    /// Arm length: shoulder joint to wrist joint.
    pub arm: f32,
    /// Leg length: hip joint to the floor.
    pub leg: f32,
    /// Neck girth at [`Landmarks::neck_y`].
    pub neck: f32,
}

/// Built-in bodies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    Slim,
    Standard,
    Strong,
    Child,
}

/// The arms' direction in the rest pose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum RestPose {
    /// Arms horizontal.
    T,
    /// Arms 45° below horizontal (default: sleeves hang naturally, armpits stay open).
    #[default]
    A,
    /// Arms 75° below horizontal, close to the body.
    Relaxed,
}

impl RestPose {
    /// Angle of the arms below the horizontal, radians.
    pub fn arm_drop(self) -> f32 {
        match self {
            RestPose::T => 0.0,
            RestPose::A => 45f32.to_radians(),
            RestPose::Relaxed => 75f32.to_radians(),
        }
    }
}

/// Why a set of measurements was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MeasurementError {
    #[error("measurement `{field}` = {value} m is not a finite positive number")]
    NotPositive { field: &'static str, value: f32 },
    #[error("measurement `{field}` = {value} m is outside the plausible range {min}..{max} m")]
    OutOfRange {
        field: &'static str,
        value: f32,
        min: f32,
        max: f32,
    },
    #[error("measurements `{text}`: {why}")]
    Parse { text: String, why: String },
    #[error("measurement `{field}` = {value} m does not fit a body {height} m tall ({why})")]
    Inconsistent {
        field: &'static str,
        value: f32,
        height: f32,
        why: &'static str,
    },
}

/// Heights (y, metres) of the landmarks where girths are measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landmarks {
    pub neck_y: f32,
    pub chest_y: f32,
    pub waist_y: f32,
    pub hip_y: f32,
    /// Crotch: where the legs separate.
    pub crotch_y: f32,
}

impl Measurements {
    pub fn preset(p: Preset) -> Measurements {
        match p {
            Preset::Standard => Measurements {
                height: 1.70,
                chest: 0.92,
                waist: 0.80,
                hip: 0.95,
                shoulder: 0.40,
                arm: 0.56,
                leg: 0.86,
                neck: 0.37,
            },
            Preset::Slim => Measurements {
                height: 1.70,
                chest: 0.84,
                waist: 0.70,
                hip: 0.88,
                shoulder: 0.37,
                arm: 0.56,
                leg: 0.87,
                neck: 0.33,
            },
            Preset::Strong => Measurements {
                height: 1.78,
                chest: 1.10,
                waist: 0.98,
                hip: 1.06,
                shoulder: 0.46,
                arm: 0.60,
                leg: 0.88,
                neck: 0.42,
            },
            Preset::Child => Measurements {
                height: 1.25,
                chest: 0.64,
                waist: 0.58,
                hip: 0.68,
                shoulder: 0.29,
                arm: 0.40,
                leg: 0.60,
                neck: 0.28,
            },
        }
    }

    /// A body as a flag or case names it: a preset name (slim, standard, strong, child),
    /// or a comma list of `name=metres` over the standard preset (`height=1.8,chest=0.95`).
    /// Validated.
    pub fn parse(text: &str) -> Result<Measurements, MeasurementError> {
        use clap::ValueEnum;
        if let Ok(p) = Preset::from_str(text.trim(), true) {
            return Ok(Measurements::preset(p));
        }
        let bad = |why: String| MeasurementError::Parse {
            text: text.to_string(),
            why,
        };
        let mut m = Measurements::preset(Preset::Standard);
        for kv in text.split(',').filter(|k| !k.trim().is_empty()) {
            let (k, v) = kv
                .split_once('=')
                .ok_or_else(|| bad(format!("`{kv}` is not name=metres or a preset")))?;
            let v: f32 = v
                .trim()
                .parse()
                .map_err(|_| bad(format!("{} = `{}` is not a number", k.trim(), v.trim())))?;
            let f = match k.trim() {
                "height" => &mut m.height,
                "chest" => &mut m.chest,
                "waist" => &mut m.waist,
                "hip" => &mut m.hip,
                "shoulder" => &mut m.shoulder,
                "arm" => &mut m.arm,
                "leg" => &mut m.leg,
                "neck" => &mut m.neck,
                other => return Err(bad(format!("unknown measurement `{other}`"))),
            };
            *f = v;
        }
        m.validate()?;
        Ok(m)
    }

    /// This body `height` tall, its lengths (shoulder, arm, leg) scaled with it so it
    /// stays proportioned; girths unchanged.
    pub fn with_height(mut self, height: f32) -> Measurements {
        let k = height / self.height;
        if k.is_finite() && k > 0.0 {
            self.shoulder *= k;
            self.arm *= k;
            self.leg *= k;
        }
        self.height = height;
        self
    }

    /// Rejects absurd bodies with an error that names the field.
    pub fn validate(&self) -> Result<(), MeasurementError> {
        let fields = [
            ("height", self.height, 0.5, 2.6),
            ("chest", self.chest, 0.3, 2.0),
            ("waist", self.waist, 0.25, 2.0),
            ("hip", self.hip, 0.3, 2.0),
            ("shoulder", self.shoulder, 0.1, 0.8),
            ("arm", self.arm, 0.15, 1.2),
            ("leg", self.leg, 0.2, 1.4),
            ("neck", self.neck, 0.15, 0.7),
        ];
        for (field, value, min, max) in fields {
            if !(value.is_finite() && value > 0.0) {
                return Err(MeasurementError::NotPositive { field, value });
            }
            if !(min..=max).contains(&value) {
                return Err(MeasurementError::OutOfRange {
                    field,
                    value,
                    min,
                    max,
                });
            }
        }
        let h = self.height;
        let rel = [
            (
                "waist",
                self.waist,
                0.75,
                "a girth larger than 3/4 of the height",
            ),
            (
                "chest",
                self.chest,
                0.8,
                "a girth larger than 4/5 of the height",
            ),
            (
                "hip",
                self.hip,
                0.8,
                "a girth larger than 4/5 of the height",
            ),
            ("leg", self.leg, 0.62, "legs longer than 62% of the height"),
            ("arm", self.arm, 0.45, "arms longer than 45% of the height"),
            (
                "shoulder",
                self.shoulder,
                0.33,
                "shoulders wider than 1/3 of the height",
            ),
        ];
        for (field, value, k, why) in rel {
            if value > k * h {
                return Err(MeasurementError::Inconsistent {
                    field,
                    value,
                    height: h,
                    why,
                });
            }
        }
        if self.leg < 0.35 * h {
            return Err(MeasurementError::Inconsistent {
                field: "leg",
                value: self.leg,
                height: h,
                why: "legs shorter than 35% of the height",
            });
        }
        if self.neck > self.chest * 0.6 {
            return Err(MeasurementError::Inconsistent {
                field: "neck",
                value: self.neck,
                height: h,
                why: "a neck girth above 60% of the chest girth",
            });
        }
        Ok(())
    }

    /// Landmark heights; the torso between hip joint and shoulder is split in fixed ratios.
    pub fn landmarks(&self) -> Landmarks {
        let sk = self.rest_joints(RestPose::A);
        let hip_joint = sk[Joint::HipLeft.index()].y;
        let shoulder = sk[Joint::ShoulderLeft.index()].y;
        let torso = shoulder - hip_joint;
        Landmarks {
            neck_y: sk[Joint::Neck.index()].y - 0.02 * self.height,
            chest_y: hip_joint + 0.70 * torso,
            waist_y: hip_joint + 0.40 * torso,
            hip_y: hip_joint + 0.02 * torso,
            crotch_y: hip_joint - 0.06 * self.height,
        }
    }

    /// Rest positions of the 25 Kinect joints (layout in the module docs).
    pub fn rest_joints(&self, pose: RestPose) -> [Vec3; JOINT_COUNT] {
        use Joint::*;
        let h = self.height;
        let mut p = [Vec3::ZERO; JOINT_COUNT];
        let mut set = |j: Joint, v: Vec3| p[j.index()] = v;
        let hip_y = self.leg;
        let shoulder_y = 0.818 * h;
        let hip_dx = 0.095 * self.hip;
        set(SpineBase, Vec3::new(0.0, hip_y + 0.02 * h, -0.01));
        set(
            SpineMid,
            Vec3::new(0.0, hip_y + 0.55 * (shoulder_y - hip_y), -0.02),
        );
        set(SpineShoulder, Vec3::new(0.0, shoulder_y + 0.005 * h, -0.02));
        set(Neck, Vec3::new(0.0, 0.865 * h, -0.01));
        set(Head, Vec3::new(0.0, 0.935 * h, 0.0));
        let knee_y = 0.53 * hip_y;
        let ankle_y = 0.045 * h;
        for (side, hip, knee, ankle, foot) in [
            (1.0, HipLeft, KneeLeft, AnkleLeft, FootLeft),
            (-1.0, HipRight, KneeRight, AnkleRight, FootRight),
        ] {
            let x = side * hip_dx;
            set(hip, Vec3::new(x, hip_y, 0.0));
            set(knee, Vec3::new(x * 0.95, knee_y, 0.01));
            set(ankle, Vec3::new(x * 0.9, ankle_y, -0.01));
            set(foot, Vec3::new(x * 0.9, 0.015 * h, 0.075 * h));
        }
        let drop = pose.arm_drop();
        let upper = 0.56 * self.arm;
        let fore = 0.44 * self.arm;
        for (side, sh, el, wr, ha, tip, th) in [
            (
                1.0,
                ShoulderLeft,
                ElbowLeft,
                WristLeft,
                HandLeft,
                HandTipLeft,
                ThumbLeft,
            ),
            (
                -1.0,
                ShoulderRight,
                ElbowRight,
                WristRight,
                HandRight,
                HandTipRight,
                ThumbRight,
            ),
        ] {
            let s = Vec3::new(side * 0.5 * self.shoulder, shoulder_y, -0.02);
            let dir = Vec3::new(side * drop.cos(), -drop.sin(), 0.0);
            let e = s + dir * upper;
            let w = e + dir * fore;
            set(sh, s);
            set(el, e);
            set(wr, w);
            set(ha, w + dir * 0.045 * h);
            set(tip, w + dir * 0.105 * h);
            set(th, w + dir * 0.035 * h + Vec3::new(0.0, 0.0, 0.03 * h));
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_is_a_valid_body() {
        for p in [
            Preset::Slim,
            Preset::Standard,
            Preset::Strong,
            Preset::Child,
        ] {
            Measurements::preset(p).validate().unwrap();
        }
    }

    #[test]
    fn a_negative_height_and_a_waist_larger_than_the_height_are_refused() {
        let mut m = Measurements::preset(Preset::Standard);
        m.height = -1.0;
        assert!(matches!(
            m.validate(),
            Err(MeasurementError::NotPositive {
                field: "height",
                ..
            })
        ));
        let mut m = Measurements::preset(Preset::Standard);
        m.waist = 1.9;
        assert!(m.validate().is_err());
    }

    #[test]
    fn the_rest_skeleton_has_the_asked_shoulder_width_arm_and_leg_length() {
        let m = Measurements::preset(Preset::Standard);
        for pose in [RestPose::T, RestPose::A, RestPose::Relaxed] {
            let j = m.rest_joints(pose);
            let sl = j[Joint::ShoulderLeft.index()];
            let sr = j[Joint::ShoulderRight.index()];
            assert!((sl.distance(sr) - m.shoulder).abs() < 1e-5);
            let arm = sl.distance(j[Joint::ElbowLeft.index()])
                + j[Joint::ElbowLeft.index()].distance(j[Joint::WristLeft.index()]);
            assert!((arm - m.arm).abs() < 1e-5);
            assert!((j[Joint::HipLeft.index()].y - m.leg).abs() < 1e-6);
            assert!(sl.x > 0.0, "the person's left is +X");
        }
    }
}
