//! The fit's moving parts: the body driven through its states (scaled LBS and the
//! collision body) and the garment simulated on it, with the slip hold that keeps the
//! garment from drifting over the skin in the motions a mirror flips.

use super::*;

/// Drives one avatar through body states: scaled LBS + the collision body.
pub(super) struct BodyDriver {
    pub(super) skinner: Skinner,
    pub(super) collision: CollisionBody,
    pub(super) rest: [Vec3; JOINT_COUNT],
    /// Bone of each Kinect joint.
    pub(super) bones: [Option<usize>; JOINT_COUNT],
}

impl BodyDriver {
    pub(super) fn new(body: &Body, collision_vertices: usize) -> Result<BodyDriver> {
        let skinner = Skinner::new(&body.avatar)?;
        let collision = CollisionBody::build(&body.avatar, &BodyPart::ALL, collision_vertices)?;
        let bones = Joint::ALL.map(|j| skinner.bone_of(j));
        Ok(BodyDriver {
            skinner,
            collision,
            rest: body.rest,
            bones,
        })
    }

    /// Poses and skins the body in state `st`.
    pub(super) fn apply(&mut self, st: &BodyState) {
        let mut length = vec![1.0f32; self.skinner.bone_count()];
        for (j, b) in self.bones.iter().enumerate() {
            if let Some(b) = b {
                length[*b] = st.length[j];
            }
        }
        for (b, &c) in length.iter().enumerate() {
            if self.skinner.bone_scale(b) != (c, st.thickness) {
                self.skinner.set_bone_scale(b, c, st.thickness);
            }
        }
        let pose = JointPose {
            world_positions: st.pose.joint_positions(&self.rest, &st.length),
            world_rotations: st.pose.world_rotations(),
        };
        self.skinner.skin_kinect(&pose);
        self.collision.update(&self.skinner);
    }

    /// The solver's colliders: the collision mesh only. The avatar's capsules (one
    /// mean radius per bone) stand off a flat torso, and with them the shirt was
    /// measured to slide off the body; the fit moves slowly, so the mesh suffices.
    pub(super) fn colliders(&self, out: &mut Colliders) {
        out.capsules.clear();
        match &mut out.mesh {
            Some((m, n)) => {
                m.positions.clone_from(&self.collision.mesh.positions);
                m.triangles.clone_from(&self.collision.mesh.triangles);
                n.clone_from(&self.collision.normals);
            }
            None => out.mesh = Some((self.collision.mesh.clone(), self.collision.normals.clone())),
        }
    }

    /// The skinned full mesh of the last state.
    pub(super) fn mesh(&self) -> TriMesh {
        TriMesh {
            positions: self.skinner.positions.clone(),
            triangles: self.skinner.triangles().to_vec(),
        }
    }
}

/// The cloth with the body it runs on, frame by frame.
pub(super) struct Simulation {
    pub(super) cloth: Cloth,
    pub(super) driver: BodyDriver,
    pub(super) prev: Colliders,
    pub(super) cur: Colliders,
    /// Untangle by orientation against the full body before each step.
    pub(super) push_out: bool,
    /// Vertices moved by that, in total.
    pub(super) pushed: u64,
    /// Gravity in the world (the settings'); the cloth's follows the body's root.
    pub(super) gravity: Vec3,
    /// Hold the garment's mirror-odd rigid slip ([`Simulation::hold_mirror_slip`]).
    pub(super) hold_mirror: bool,
    /// The body's root rotation in the last state: its axes are the slip's.
    pub(super) frame: Quat,
    /// The skin under the garment at a frame's start and its displacement over the frame
    /// (buffers).
    pub(super) skin_at: Vec<Vec3>,
    pub(super) skin_d: Vec<Vec3>,
    /// Nearest collision vertices of the garment at a frame's start (restore frames).
    pub(super) grid: MeshGrid,
    pub(super) body_before: Vec<Vec3>,
    pub(super) x_before: Vec<Vec3>,
}

/// A rigid motion of the garment per unit amplitude, at offset `r` from its centre.
#[derive(Clone, Copy)]
pub(super) enum RigidMode {
    Shift(Vec3),
    Turn(Vec3),
}

impl RigidMode {
    pub(super) fn at(self, r: Vec3) -> Vec3 {
        match self {
            RigidMode::Shift(a) => a,
            RigidMode::Turn(a) => a.cross(r),
        }
    }
}

/// Rigid modes of the garment held over the skin ([`Simulation::hold_mirror_slip`]).
pub(super) const MODES: usize = 3;

/// Rigid modes about the centre of a set of points, with their Gram matrix inverted once:
/// the least-squares amplitudes of any motion of those points.
pub(super) struct ModeBasis {
    pub(super) modes: [RigidMode; MODES],
    pub(super) centre: Vec3,
    pub(super) inverse: Mat3,
}

impl ModeBasis {
    /// None when the points cannot tell the modes apart (too few, or in a line).
    pub(super) fn new(modes: [RigidMode; MODES], at: &[Vec3]) -> Option<ModeBasis> {
        let centre = at.iter().copied().sum::<Vec3>() / at.len().max(1) as f32;
        let mut g = [[0.0f32; MODES]; MODES];
        for p in at {
            let u = modes.map(|m| m.at(*p - centre));
            for k in 0..MODES {
                for l in 0..MODES {
                    g[k][l] += u[k].dot(u[l]);
                }
            }
        }
        let m = Mat3::from_cols_array_2d(&g);
        let scale = g[0][0] * g[1][1] * g[2][2];
        let separable = scale.is_finite() && scale > 0.0 && m.determinant() > 1e-6 * scale;
        separable.then(|| ModeBasis {
            modes,
            centre,
            inverse: m.inverse(),
        })
    }

    /// Amplitudes of the motion `d` (one vector per point, in the points' order).
    pub(super) fn amplitudes(&self, at: &[Vec3], d: impl Iterator<Item = Vec3>) -> [f32; MODES] {
        let mut b = [0.0f32; MODES];
        for (p, dp) in at.iter().zip(d) {
            for (k, m) in self.modes.iter().enumerate() {
                b[k] += m.at(*p - self.centre).dot(dp);
            }
        }
        (self.inverse * Vec3::from(b)).to_array()
    }

    /// The motion of amplitudes `a` at `p`.
    pub(super) fn motion(&self, p: Vec3, a: [f32; MODES]) -> Vec3 {
        self.modes
            .iter()
            .zip(a)
            .map(|(m, ak)| m.at(p - self.centre) * ak)
            .sum()
    }
}

/// Search radius (m) for the skin under a garment vertex when the slip is held: a loose
/// hem hangs a few cm off; the skin's motion is fitted on the skin found within it.
pub(super) const SLIP_REACH: f32 = 0.1;

/// Gravity for a fit in `pose`: along the body's own down axis (the world's turned by the
/// root rotation). A fit is about shape, not placement: a pose whose root is turned over
/// (MakeHuman's gym pose is a dive, root −160° about X) would otherwise pour the garment
/// off over the head. For upright poses this is the world's gravity.
pub fn body_gravity(pose: &KinectPose, world: Vec3) -> Vec3 {
    pose.local[Joint::SpineBase.index()] * world
}

impl Simulation {
    /// Moves the body to `st` over one frame and steps the cloth.
    pub(super) fn step_to(&mut self, st: &BodyState) {
        self.begin_frame(true);
        self.driver.apply(st);
        self.face(&st.pose);
        std::mem::swap(&mut self.prev, &mut self.cur);
        self.driver.colliders(&mut self.cur);
        self.untangle();
        self.cloth.step(&self.prev, &self.cur, false);
        self.hold_mirror_slip(true);
    }

    /// Turns the cloth's gravity and the slip's axes to the body's root in `pose`.
    pub(super) fn face(&mut self, pose: &KinectPose) {
        self.frame = pose.local[Joint::SpineBase.index()];
        self.cloth.settings.gravity = body_gravity(pose, self.gravity).into();
    }

    /// One frame on the body standing still.
    pub(super) fn step_static(&mut self) {
        self.begin_frame(false);
        self.untangle();
        self.cloth.step(&self.cur, &self.cur, false);
        self.hold_mirror_slip(false);
    }

    /// Remembers where the garment (and, when the body moves this frame, the body) starts.
    pub(super) fn begin_frame(&mut self, body_moves: bool) {
        if !self.hold_mirror {
            return;
        }
        self.x_before.clone_from(&self.cloth.x);
        if body_moves {
            self.body_before
                .clone_from(&self.driver.collision.mesh.positions);
        }
    }

    /// Takes the garment's mirror-odd rigid slip over the frame out of its positions and
    /// velocities: three degrees of freedom, the rigid motions that a left-right mirror
    /// flips (sideways shift, turn about the body's vertical axis, roll about its forward
    /// axis, about the garment's centre). On a left-right symmetric body nothing
    /// pushes a garment along them but numerical asymmetry (its mesh, the sweeps' order);
    /// a shirt hangs from the shoulders along modes that nothing opposes, and without
    /// friction it drifted 1-2.5 cm to one side or the other, or turned or rolled by a
    /// degree. The slip is the garment's motion in those modes (least squares) less the
    /// skin's under it (each garment vertex's nearest collision vertex at the frame's
    /// start, fitted on the skin's own points), so a body that steps aside or turns in
    /// its restore still carries its shirt; every other motion is the solver's.
    pub(super) fn hold_mirror_slip(&mut self, body_moved: bool) {
        if !self.hold_mirror || self.cloth.x.is_empty() {
            return;
        }
        let modes = [
            RigidMode::Shift(self.frame * Vec3::X),
            RigidMode::Turn(self.frame * Vec3::Y),
            RigidMode::Turn(self.frame * Vec3::Z),
        ];
        // The skin's own rigid motion under the garment, fitted on the skin's points (a
        // turning body turns the skin under a shirt by its angle, though the shirt lies
        // farther out).
        let mut skin = [0.0f32; MODES];
        if body_moved {
            let after = &self.driver.collision.mesh.positions;
            self.grid.rebuild(&self.body_before, SLIP_REACH);
            self.skin_at.clear();
            self.skin_d.clear();
            for q in &self.x_before {
                if let Some(j) = self.grid.nearest(&self.body_before, *q) {
                    let j = j as usize;
                    self.skin_at.push(self.body_before[j]);
                    self.skin_d.push(after[j] - self.body_before[j]);
                }
            }
            match ModeBasis::new(modes, &self.skin_at) {
                Some(b) => skin = b.amplitudes(&self.skin_at, self.skin_d.iter().copied()),
                None if self.skin_at.is_empty() => {}
                None => return,
            }
        }
        let Some(basis) = ModeBasis::new(modes, &self.x_before) else {
            return;
        };
        let at = &self.x_before;
        let moved = basis.amplitudes(at, self.cloth.x.iter().zip(at).map(|(a, b)| *a - *b));
        let speed = basis.amplitudes(at, self.cloth.v.iter().copied());
        let dt = self.cloth.settings.dt.max(1e-6);
        let slip: [f32; MODES] = std::array::from_fn(|k| moved[k] - skin[k]);
        let v_slip: [f32; MODES] = std::array::from_fn(|k| speed[k] - skin[k] / dt);
        if !(slip.iter().chain(&v_slip).all(|s| s.is_finite())) {
            return;
        }
        for (i, r) in at.iter().enumerate() {
            self.cloth.x[i] -= basis.motion(*r, slip);
            self.cloth.v[i] -= basis.motion(*r, v_slip);
        }
    }

    /// Before a step: garment vertices inside the (full, skinned) body go out through
    /// the nearest skin, so the solver starts every frame untangled; the step's result
    /// (what is measured) is the solver's own.
    pub(super) fn untangle(&mut self) {
        if !self.push_out {
            return;
        }
        let mesh = self.driver.mesh();
        let th = self.cloth.settings.thickness;
        self.pushed += InsideProbe::new(&mesh).push_out(
            &mut self.cloth.x,
            &mut self.cloth.v,
            PENETRATION_TOLERANCE * 0.5,
            th,
        ) as u64;
    }

    pub(super) fn rms_speed(&self) -> f32 {
        let n = self.cloth.v.len().max(1) as f32;
        (self.cloth.v.iter().map(|v| v.length_squared()).sum::<f32>() / n).sqrt()
    }

    pub(super) fn penetrating(&self) -> usize {
        let mesh = self.driver.mesh();
        InsideProbe::new(&mesh)
            .count(&self.cloth.x, PENETRATION_TOLERANCE)
            .penetrating
    }

    /// Static frames until no vertex penetrates (when `clear`) and the garment is
    /// settled, within `(min, max)` frames. Returns the frames run and whether it got there.
    pub(super) fn settle(
        &mut self,
        (min, max): (usize, usize),
        speed: f32,
        clear: bool,
    ) -> (usize, bool) {
        let mut k = 0;
        while k < max {
            self.step_static();
            k += 1;
            if k >= min
                && k % 5 == 0
                && self.rms_speed() < speed
                && !self.cloth.has_nan()
                && (!clear || self.penetrating() == 0)
            {
                return (k, true);
            }
        }
        let ok = self.rms_speed() < speed && (!clear || self.penetrating() == 0);
        (k, ok)
    }
}
