//! Graspable objects and the table: geometry plus the physical properties the sensor and
//! grasp models read — mass, friction, stiffness (002 measured it per object, Table 2/3),
//! IR reflectivity (000: the peak proximity value scales the reference model; shiny and
//! transparent objects give no optical return) and surface texture (003: the mouse sensor
//! needs texture to track).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::geometry::{Geometry, Part, Primitive};

/// A primitive or compound shape as written in world files (metres; cylinders along z).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ShapeSpec {
    /// Box with full side lengths (x, y, z) [m].
    Box { size: (f64, f64, f64) },
    /// Cylinder standing on z.
    Cylinder { diameter: f64, height: f64 },
    /// Sphere.
    Sphere { diameter: f64 },
    /// Several primitives rigidly joined, each with a pose in the object frame.
    Compound { parts: Vec<CompoundPart> },
}

/// One part of a compound shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompoundPart {
    /// The part's shape (not itself a compound).
    pub shape: ShapeSpec,
    /// Its pose in the object frame.
    #[serde(default)]
    pub pose: PoseSpec,
}

/// A pose: position [m] and roll-pitch-yaw [rad] (`R = Rz(yaw) Ry(pitch) Rx(roll)`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct PoseSpec {
    /// Position.
    #[serde(default)]
    pub xyz: (f64, f64, f64),
    /// Roll, pitch, yaw.
    #[serde(default)]
    pub rpy: (f64, f64, f64),
}

impl PoseSpec {
    /// As an isometry.
    pub fn isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.xyz.0, self.xyz.1, self.xyz.2),
            UnitQuaternion::from_euler_angles(self.rpy.0, self.rpy.1, self.rpy.2),
        )
    }

    fn is_finite(&self) -> bool {
        [
            self.xyz.0, self.xyz.1, self.xyz.2, self.rpy.0, self.rpy.1, self.rpy.2,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

impl ShapeSpec {
    /// The shape scaled by `f` about the object frame's origin (parts' positions too).
    pub fn scaled(&self, f: f64) -> Self {
        match self {
            Self::Box { size } => Self::Box {
                size: (size.0 * f, size.1 * f, size.2 * f),
            },
            Self::Cylinder { diameter, height } => Self::Cylinder {
                diameter: diameter * f,
                height: height * f,
            },
            Self::Sphere { diameter } => Self::Sphere {
                diameter: diameter * f,
            },
            Self::Compound { parts } => Self::Compound {
                parts: parts
                    .iter()
                    .map(|p| CompoundPart {
                        shape: p.shape.scaled(f),
                        pose: PoseSpec {
                            xyz: (p.pose.xyz.0 * f, p.pose.xyz.1 * f, p.pose.xyz.2 * f),
                            rpy: p.pose.rpy,
                        },
                    })
                    .collect(),
            },
        }
    }

    /// Check sizes are positive and finite; compounds are one level deep and non-empty.
    pub fn validate(&self, nested: bool) -> Result<(), String> {
        let pos = |v: f64, what: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "{what} must be a positive number of metres, got {v}"
                ))
            }
        };
        match self {
            Self::Box { size } => {
                pos(size.0, "box size x")?;
                pos(size.1, "box size y")?;
                pos(size.2, "box size z")
            }
            Self::Cylinder { diameter, height } => {
                pos(*diameter, "cylinder diameter")?;
                pos(*height, "cylinder height")
            }
            Self::Sphere { diameter } => pos(*diameter, "sphere diameter"),
            Self::Compound { parts } => {
                if nested {
                    return Err("a compound part cannot itself be a compound".into());
                }
                if parts.is_empty() {
                    return Err("a compound needs at least one part".into());
                }
                for p in parts {
                    if !p.pose.is_finite() {
                        return Err("compound part pose must be finite".into());
                    }
                    p.shape.validate(true)?;
                }
                Ok(())
            }
        }
    }

    /// The geometry (parts) of the shape.
    pub fn geometry(&self) -> Geometry {
        let mut g = Geometry::default();
        self.push_parts(&Isometry3::identity(), &mut g.parts);
        g
    }

    fn push_parts(&self, local: &Isometry3<f64>, out: &mut Vec<Part>) {
        match self {
            Self::Box { size } => out.push(Part::new(
                Primitive::Cuboid {
                    half: Vector3::new(size.0, size.1, size.2) / 2.0,
                },
                *local,
            )),
            Self::Cylinder { diameter, height } => out.push(Part::new(
                Primitive::Cylinder {
                    radius: diameter / 2.0,
                    half_height: height / 2.0,
                },
                *local,
            )),
            Self::Sphere { diameter } => out.push(Part::new(
                Primitive::Sphere {
                    radius: diameter / 2.0,
                },
                *local,
            )),
            Self::Compound { parts } => {
                for p in parts {
                    p.shape.push_parts(&(local * p.pose.isometry()), out);
                }
            }
        }
    }
}

/// How far an object's physical properties may differ from the world file's, trial by trial:
/// each is drawn once when the world is built (seeded), uniformly within ± its fraction of
/// the nominal value. For experiments whose objects' masses, friction, sizes and brightness
/// nobody measured: a controller must not depend on the one value the world file happens to
/// give.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct PropertySpread {
    /// Of the mass.
    #[serde(default)]
    pub mass: f64,
    /// Of the friction coefficient.
    #[serde(default)]
    pub friction: f64,
    /// Of the size (every dimension scaled together).
    #[serde(default)]
    pub size: f64,
    /// Of the IR reflectivity (held within the [0, 2] a surface may have).
    #[serde(default)]
    pub reflectivity: f64,
}

impl PropertySpread {
    /// The object `spec` with its properties drawn from `rng` (one draw per property, in a
    /// fixed order, even for a zero spread, so adding a spread leaves later draws alone).
    pub fn draw(&self, spec: &ObjectSpec, rng: &mut impl rand::Rng) -> ObjectSpec {
        let mut factor = |spread: f64| {
            let u: f64 = rng.random_range(-1.0..1.0);
            1.0 + spread * u
        };
        let (m, mu, size) = (factor(self.mass), factor(self.friction), factor(self.size));
        let brightness = factor(self.reflectivity);
        let mut o = spec.clone();
        o.mass *= m;
        o.friction *= mu;
        o.reflectivity = (o.reflectivity * brightness).min(MAX_REFLECTIVITY);
        if self.size > 0.0 {
            o.shape = o.shape.scaled(size);
            // The centre of mass scales with the shape, so it stays inside it.
            o.com = (o.com.0 * size, o.com.1 * size, o.com.2 * size);
        }
        o
    }

    fn validate(&self) -> Result<(), String> {
        for (v, what) in [
            (self.mass, "mass"),
            (self.friction, "friction"),
            (self.size, "size"),
            (self.reflectivity, "reflectivity"),
        ] {
            if !(v.is_finite() && (0.0..0.9).contains(&v)) {
                return Err(format!(
                    "property spread of the {what} must be in [0, 0.9), got {v}"
                ));
            }
        }
        Ok(())
    }
}

/// Random placement error applied once when the world is built (seeded).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct PlacementNoise {
    /// Standard deviation of the x and y position on the table [m].
    #[serde(default)]
    pub xy: f64,
    /// Standard deviation of the yaw about the vertical [rad].
    #[serde(default)]
    pub yaw: f64,
}

/// Object description as written in a world file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectSpec {
    /// Unique name.
    pub name: String,
    /// Where the size comes from (document, table), for reports.
    #[serde(default)]
    pub source: String,
    /// Geometry.
    pub shape: ShapeSpec,
    /// Pose. With `on_table` (default), z is the gap between the object's lowest point and
    /// the table top (0 = resting on it); otherwise the pose is absolute in the world.
    #[serde(default)]
    pub pose: PoseSpec,
    /// Whether the pose is relative to the table top.
    #[serde(default = "default_true")]
    pub on_table: bool,
    /// A fixed object (a fixture: a calibration card on a post, a shelf): it stays exactly at
    /// its pose — no gravity, never pushed, tipped, grasped, lifted or dropped. The hands treat
    /// it like the table, an immovable obstacle that stops the links touching it (with this
    /// object's `stiffness`); proximity, tactile and mouse sensors see it like any object.
    /// With `on_table: false` the pose is absolute; with `on_table: true` (the default) it is
    /// "fixed where it rests": placed as a resting object would be (z = the gap between its
    /// lowest point and the table top) and held there, even with a gap (it does not fall).
    /// Placement noise applies to it as to any object, so a fixture whose pose must be exact
    /// gives none (the default). Default `false`.
    #[serde(default)]
    pub fixed: bool,
    /// Mass [kg].
    pub mass: f64,
    /// Centre of mass in the object frame [m] (e.g. a weight inside the tube of 003).
    #[serde(default)]
    pub com: (f64, f64, f64),
    /// Coulomb friction coefficient against the finger pads.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Contact stiffness [N/m] (002 Tables 2 and 3).
    #[serde(default = "default_stiffness")]
    pub stiffness: f64,
    /// IR reflectivity relative to the proximity reference surface (1 = the calibration
    /// surface of 000; 0 = no optical return: shiny can, transparent cup).
    #[serde(default = "default_reflectivity")]
    pub reflectivity: f64,
    /// Specular albedo at the sensors' 950 nm (0 matte, the default; ≈ 0.04 plastic; ≈ 0.9
    /// polished metal): glossy surfaces read brighter face-on and fall off faster with tilt.
    #[serde(default)]
    pub gloss: f64,
    /// Roughness of the specular lobe (Beckmann rms slope).
    #[serde(default = "default_roughness")]
    pub roughness: f64,
    /// Surface texture for the optical mouse sensor, 0 (glossy, untrackable) to 1.
    #[serde(default = "default_texture")]
    pub texture: f64,
    /// Placement noise.
    #[serde(default)]
    pub placement_noise: PlacementNoise,
    /// Spread of the mass, friction and size drawn per world (default: none).
    #[serde(default)]
    pub property_spread: PropertySpread,
    /// The name of an object earlier in the file this one stands flush against (000 placed
    /// "some objects flush against each other"): it moves with that object's placement draw
    /// and is then slid along the line between their origins until the two touch
    /// ([`crate::placement`]). Its own placement noise must be zero. Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flush_against: Option<String>,
}

fn default_true() -> bool {
    true
}
fn default_friction() -> f64 {
    0.6
}
fn default_stiffness() -> f64 {
    20_000.0
}
fn default_reflectivity() -> f64 {
    0.5
}
fn default_texture() -> f64 {
    0.7
}
fn default_roughness() -> f64 {
    crate::sensors::proximity::DEFAULT_ROUGHNESS
}

/// Check a surface's optics (reflectivity, gloss, roughness).
/// The brightest a surface may be, relative to the calibration surface.
pub const MAX_REFLECTIVITY: f64 = 2.0;

/// The properties of `objects` as a world built on `seed` draws them ([`PropertySpread`],
/// one stream for all, in file order): what an experiment that measures an object's
/// instance on its own rig must measure.
pub fn drawn_properties(objects: &[ObjectSpec], seed: u64) -> Vec<ObjectSpec> {
    use rand::SeedableRng;
    // A stream of its own, so that spreading a property moves no placement or sensor draw.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(3);
    objects
        .iter()
        .map(|o| o.property_spread.draw(o, &mut rng))
        .collect()
}

fn validate_optics(reflectivity: f64, gloss: f64, roughness: f64) -> Result<(), String> {
    if !(reflectivity.is_finite() && (0.0..=MAX_REFLECTIVITY).contains(&reflectivity)) {
        return Err(format!(
            "reflectivity must be in [0, 2], got {reflectivity}"
        ));
    }
    if !(gloss.is_finite() && (0.0..=1.0).contains(&gloss)) {
        return Err(format!("gloss must be in [0, 1], got {gloss}"));
    }
    if !(roughness.is_finite() && roughness > 0.0 && roughness <= 1.0) {
        return Err(format!("roughness must be in (0, 1], got {roughness}"));
    }
    Ok(())
}

impl ObjectSpec {
    /// What the proximity sensors' light does at the object's surface.
    pub fn optics(&self) -> crate::sensors::proximity::Surface {
        crate::sensors::proximity::Surface {
            reflectivity: self.reflectivity,
            gloss: self.gloss,
            roughness: self.roughness,
        }
    }

    /// Check the physical properties.
    pub fn validate(&self) -> Result<(), String> {
        self.shape.validate(false)?;
        let pos = |v: f64, what: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{what} must be positive, got {v}"))
            }
        };
        pos(self.mass, "mass [kg]")?;
        pos(self.stiffness, "stiffness [N/m]")?;
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(format!("friction must be ≥ 0, got {}", self.friction));
        }
        validate_optics(self.reflectivity, self.gloss, self.roughness)?;
        if !(self.texture.is_finite() && (0.0..=2.0).contains(&self.texture)) {
            return Err(format!("texture must be in [0, 2], got {}", self.texture));
        }
        if !self.pose.is_finite()
            || ![self.com.0, self.com.1, self.com.2]
                .iter()
                .all(|v| v.is_finite())
        {
            return Err("pose and com must be finite".into());
        }
        if !(self.placement_noise.xy >= 0.0 && self.placement_noise.yaw >= 0.0) {
            return Err("placement noise must be ≥ 0".into());
        }
        self.property_spread.validate()?;
        if self.flush_against.is_some() && self.placement_noise != PlacementNoise::default() {
            return Err(
                "an object flush against another moves with it: its placement noise must be zero"
                    .into(),
            );
        }
        Ok(())
    }
}

/// The table: a slab whose top is at `height`, centred at (x, y).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TableSpec {
    /// Height of the table top above the floor (world z = 0) [m]. 003: about 0.75 m.
    pub height: f64,
    /// Centre of the top in x, y [m].
    #[serde(default)]
    pub center: (f64, f64),
    /// Size of the top in x, y [m].
    pub size: (f64, f64),
    /// Friction against objects (pushing an object along the top).
    #[serde(default = "default_table_friction")]
    pub friction: f64,
    /// IR reflectivity (the proximity sensors see the table too).
    #[serde(default = "default_reflectivity")]
    pub reflectivity: f64,
    /// Specular albedo of the top (0 matte).
    #[serde(default)]
    pub gloss: f64,
    /// Roughness of its specular lobe.
    #[serde(default = "default_roughness")]
    pub roughness: f64,
    /// Texture for the mouse sensor.
    #[serde(default = "default_texture")]
    pub texture: f64,
}

fn default_table_friction() -> f64 {
    0.4
}

impl TableSpec {
    /// Check the top's optics.
    pub fn validate_optics(&self) -> Result<(), String> {
        validate_optics(self.reflectivity, self.gloss, self.roughness)
    }

    /// What the proximity sensors' light does at the top.
    pub fn optics(&self) -> crate::sensors::proximity::Surface {
        crate::sensors::proximity::Surface {
            reflectivity: self.reflectivity,
            gloss: self.gloss,
            roughness: self.roughness,
        }
    }

    /// The slab's geometry (5 cm thick) and pose.
    pub fn body(&self) -> (Geometry, Isometry3<f64>) {
        let t = 0.05;
        (
            Geometry::single(Primitive::Cuboid {
                half: Vector3::new(self.size.0 / 2.0, self.size.1 / 2.0, t / 2.0),
            }),
            Isometry3::translation(self.center.0, self.center.1, self.height - t / 2.0),
        )
    }

    /// Whether (x, y) is over the top.
    pub fn covers(&self, x: f64, y: f64) -> bool {
        (x - self.center.0).abs() <= self.size.0 / 2.0
            && (y - self.center.1).abs() <= self.size.1 / 2.0
    }
}

/// What an object is doing, in the grasp model's terms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ObjectMotion {
    /// Resting on the table (or on the floor).
    Resting,
    /// Falling freely.
    Falling,
    /// Held by a hand (index into the world's hands), moving with it, possibly slipping.
    Held { hand: usize },
    /// Taken by the receiver agent (handed over).
    WithReceiver,
    /// A fixed object ([`ObjectSpec::fixed`]): immovable, for ever, in this state.
    Fixed,
}

/// A simulated object.
#[derive(Debug, Clone)]
pub struct Object {
    /// Its description.
    pub spec: ObjectSpec,
    /// Geometry in the object frame.
    pub geometry: Geometry,
    /// Current pose in the world.
    pub pose: Isometry3<f64>,
    /// Linear velocity of the object frame [m/s].
    pub velocity: Vector3<f64>,
    /// Linear acceleration in the last step [m/s²].
    pub acceleration: Vector3<f64>,
    /// Motion state.
    pub motion: ObjectMotion,
    /// Pose relative to the holding hand's palm while held.
    pub in_hand: Option<Isometry3<f64>>,
    /// Angular velocity of in-hand rotation relative to the palm, world frame [rad/s].
    pub in_hand_spin: Vector3<f64>,
    /// Resting height of the object frame when first placed (lift detection; after being
    /// knocked over, its height lying down).
    pub rest_z: f64,
    /// Pose when first placed (after placement noise), for the displacement in the truth.
    pub initial_pose: Isometry3<f64>,
    /// Radius of a sphere about the object origin that contains it [m] (broad phase).
    pub bounding_radius: f64,
}

impl Object {
    /// Build from a spec at a world pose.
    pub fn new(spec: ObjectSpec, pose: Isometry3<f64>) -> Self {
        let geometry = spec.shape.geometry();
        let motion = if spec.fixed {
            ObjectMotion::Fixed
        } else {
            ObjectMotion::Resting
        };
        let bounding_radius = geometry.bounding_radius();
        Self {
            bounding_radius,
            spec,
            geometry,
            pose,
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            motion,
            in_hand: None,
            in_hand_spin: Vector3::zeros(),
            rest_z: pose.translation.z,
            initial_pose: pose,
        }
    }

    /// Centre of mass in the world.
    pub fn com_world(&self) -> Point3<f64> {
        self.pose * Point3::new(self.spec.com.0, self.spec.com.1, self.spec.com.2)
    }

    /// Weight [N] under gravity `g` [m/s²].
    pub fn weight(&self, g: f64) -> f64 {
        self.spec.mass * g
    }
}
