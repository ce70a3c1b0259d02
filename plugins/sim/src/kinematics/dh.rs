//! Standard (distal) Denavit–Hartenberg chains: `T_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)`,
//! the convention of the tables in `reference/hardware-protocols.md` §10.

use nalgebra::{DMatrix, Isometry3, Translation3, UnitQuaternion, Vector3};

use super::KinematicsError;

/// One DH link. `theta_offset` is added to the joint variable (Baxter's s1 has +π/2, §10.4).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DhLink {
    /// Link length along the new x axis [m].
    pub a: f64,
    /// Link twist about the new x axis [rad].
    pub alpha: f64,
    /// Link offset along the previous z axis [m].
    pub d: f64,
    /// Constant added to the joint angle [rad].
    pub theta_offset: f64,
}

impl DhLink {
    /// A link from the table's columns.
    pub const fn new(a: f64, alpha: f64, d: f64, theta_offset: f64) -> Self {
        Self {
            a,
            alpha,
            d,
            theta_offset,
        }
    }

    /// `Rz(θ) Tz(d) Tx(a) Rx(α)` for joint value `q`.
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        let theta = q + self.theta_offset;
        let (s, c) = theta.sin_cos();
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), self.alpha);
        Isometry3::from_parts(Translation3::new(self.a * c, self.a * s, self.d), rotation)
    }
}

/// A serial chain of revolute DH joints between a base frame and a tool frame.
#[derive(Debug, Clone, PartialEq)]
pub struct DhChain {
    /// The links, base to flange.
    pub links: Vec<DhLink>,
    /// Pose of the chain's base frame in the parent (world or torso) frame.
    pub base: Isometry3<f64>,
    /// Fixed transform from the last DH frame (the flange) to the tool frame.
    pub tool: Isometry3<f64>,
}

impl DhChain {
    /// A chain with identity base and tool.
    pub fn new(links: Vec<DhLink>) -> Self {
        Self {
            links,
            base: Isometry3::identity(),
            tool: Isometry3::identity(),
        }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.links.len()
    }

    pub(crate) fn check_len(&self, q: &[f64]) -> Result<(), KinematicsError> {
        self.check(q)
    }

    fn check(&self, q: &[f64]) -> Result<(), KinematicsError> {
        if q.len() != self.dof() {
            return Err(KinematicsError::WrongJointCount {
                expected: self.dof(),
                got: q.len(),
            });
        }
        if q.iter().any(|v| !v.is_finite()) {
            return Err(KinematicsError::NonFinite);
        }
        Ok(())
    }

    /// The flange pose (last DH frame, without the tool) in the parent frame.
    pub fn flange(&self, q: &[f64]) -> Result<Isometry3<f64>, KinematicsError> {
        self.check(q)?;
        Ok(self
            .links
            .iter()
            .zip(q)
            .fold(self.base, |t, (l, &qi)| t * l.transform(qi)))
    }

    /// The tool pose (flange · tool) in the parent frame.
    pub fn forward(&self, q: &[f64]) -> Result<Isometry3<f64>, KinematicsError> {
        Ok(self.flange(q)? * self.tool)
    }

    /// Frames 0..=n (base, then after each joint), tool frame not included.
    pub fn frames(&self, q: &[f64]) -> Result<Vec<Isometry3<f64>>, KinematicsError> {
        self.check(q)?;
        let mut out = Vec::with_capacity(self.dof() + 1);
        let mut t = self.base;
        out.push(t);
        for (l, &qi) in self.links.iter().zip(q) {
            t *= l.transform(qi);
            out.push(t);
        }
        Ok(out)
    }

    /// Geometric Jacobian of the tool frame (6×n, rows: linear velocity then angular
    /// velocity, in the parent frame). Joint i turns about z of frame i−1.
    pub fn jacobian(&self, q: &[f64]) -> Result<DMatrix<f64>, KinematicsError> {
        let frames = self.frames(q)?;
        let tool = frames[self.dof()] * self.tool;
        let pe = tool.translation.vector;
        let mut j = DMatrix::zeros(6, self.dof());
        for i in 0..self.dof() {
            let f = &frames[i];
            let z = f.rotation * Vector3::z();
            let p = f.translation.vector;
            let lin = z.cross(&(pe - p));
            for r in 0..3 {
                j[(r, i)] = lin[r];
                j[(r + 3, i)] = z[r];
            }
        }
        Ok(j)
    }
}
