//! Spatial (6D) algebra in Featherstone's conventions.
//!
//! Motion vectors are `[ω; v]`, force vectors `[n; f]`, both expressed in a
//! body frame. A Plücker transform `X_BA` (here [`Transform`]) maps motion
//! vectors from frame A to frame B: `X = [E 0; -E r× E]`, where `E` rotates
//! A coordinates into B coordinates and `r` is the position of B's origin in
//! A coordinates (Featherstone, *Rigid Body Dynamics Algorithms*, §2.8).
//! Everything here is fixed-size and allocation-free.
#![allow(non_snake_case)]

use nalgebra::{Matrix3, Matrix6, Unit, Vector3, Vector6};

/// `a × b`, scalar (nalgebra's generic componentwise ops cost more in hot loops).
#[inline(always)]
pub fn cross3(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x)
}

#[inline(always)]
fn add3(a: Vector3<f64>, b: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(a.x + b.x, a.y + b.y, a.z + b.z)
}

#[inline(always)]
fn sub3(a: Vector3<f64>, b: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(a.x - b.x, a.y - b.y, a.z - b.z)
}

/// 3×3 cross-product matrix `a×`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

#[inline]
fn ang(m: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(m[0], m[1], m[2])
}
#[inline]
fn lin(m: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(m[3], m[4], m[5])
}
#[inline]
fn join(a: Vector3<f64>, b: Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// Spatial motion cross product `m1 × m2` (`crm(m1) m2`).
#[inline]
pub fn cross_motion(m1: &Vector6<f64>, m2: &Vector6<f64>) -> Vector6<f64> {
    let (w1, v1) = (ang(m1), lin(m1));
    let (w2, v2) = (ang(m2), lin(m2));
    join(cross3(&w1, &w2), add3(cross3(&w1, &v2), cross3(&v1, &w2)))
}

/// Spatial force cross product `m × f` (`crf(m) f = -crm(m)ᵀ f`).
#[inline]
pub fn cross_force(m: &Vector6<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let (w, v) = (ang(m), lin(m));
    let (n, fl) = (ang(f), lin(f));
    join(add3(cross3(&w, &n), cross3(&v, &fl)), cross3(&w, &fl))
}

/// `a b` for 3×3 matrices, unrolled (nalgebra's generic small-matrix product
/// costs several times more instructions in these hot loops).
#[inline(always)]
pub fn mul3(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| a[(i, 0)] * b[(0, j)] + a[(i, 1)] * b[(1, j)] + a[(i, 2)] * b[(2, j)])
}

/// `aᵀ b` for 3×3 matrices, unrolled.
#[inline(always)]
pub fn tr_mul3(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| a[(0, i)] * b[(0, j)] + a[(1, i)] * b[(1, j)] + a[(2, i)] * b[(2, j)])
}

/// `a v`, unrolled.
#[inline(always)]
pub fn mul3v(a: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        a[(0, 0)] * v.x + a[(0, 1)] * v.y + a[(0, 2)] * v.z,
        a[(1, 0)] * v.x + a[(1, 1)] * v.y + a[(1, 2)] * v.z,
        a[(2, 0)] * v.x + a[(2, 1)] * v.y + a[(2, 2)] * v.z,
    )
}

/// `aᵀ v`, unrolled.
#[inline(always)]
pub fn tr_mul3v(a: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        a[(0, 0)] * v.x + a[(1, 0)] * v.y + a[(2, 0)] * v.z,
        a[(0, 1)] * v.x + a[(1, 1)] * v.y + a[(2, 1)] * v.z,
        a[(0, 2)] * v.x + a[(1, 2)] * v.y + a[(2, 2)] * v.z,
    )
}

/// A Plücker transform `X_BA` from frame A to frame B, stored as (E, r).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Rotation taking A coordinates to B coordinates.
    pub E: Matrix3<f64>,
    /// Position of B's origin, in A coordinates.
    pub r: Vector3<f64>,
}

impl Default for Transform {
    fn default() -> Self {
        Self::identity()
    }
}

impl Transform {
    pub fn identity() -> Self {
        Self { E: Matrix3::identity(), r: Vector3::zeros() }
    }

    /// The transform from A to B, given B's pose in A: `R_AB` (the columns are B's
    /// axes in A coordinates) and `p_AB` (B's origin in A).
    pub fn from_pose(R_AB: &Matrix3<f64>, p_AB: &Vector3<f64>) -> Self {
        Self { E: R_AB.transpose(), r: *p_AB }
    }

    /// The pose of B in A, `(R_AB, p_AB)`: the inverse of [`Transform::from_pose`].
    pub fn pose(&self) -> (Matrix3<f64>, Vector3<f64>) {
        (self.E.transpose(), self.r)
    }

    /// Frame B rotated by `angle` about the unit `axis` (in A coordinates) relative to A.
    ///
    /// Rodrigues' formula with the operations of nalgebra's
    /// `Rotation3::from_axis_angle` (bitwise the same; tested), written out
    /// so that it always inlines into the joint-transform loop (the library
    /// call sometimes stays a call there, a quarter of that loop's time).
    #[inline(always)]
    pub fn rotation(axis: &Unit<Vector3<f64>>, angle: f64) -> Self {
        if angle == 0.0 {
            return Self::identity();
        }
        let (ux, uy, uz) = (axis.x, axis.y, axis.z);
        let (sqx, sqy, sqz) = (ux * ux, uy * uy, uz * uz);
        let (sin, cos) = angle.sin_cos();
        let one_m_cos = 1.0 - cos;
        // E = Rᵀ, R as nalgebra builds it (row-major arguments of Matrix3::new).
        let R = Matrix3::new(
            sqx + (1.0 - sqx) * cos,
            ux * uy * one_m_cos - uz * sin,
            ux * uz * one_m_cos + uy * sin,
            ux * uy * one_m_cos + uz * sin,
            sqy + (1.0 - sqy) * cos,
            uy * uz * one_m_cos - ux * sin,
            ux * uz * one_m_cos - uy * sin,
            uy * uz * one_m_cos + ux * sin,
            sqz + (1.0 - sqz) * cos,
        );
        Self { E: R.transpose(), r: Vector3::zeros() }
    }

    /// Frame B translated by `r` (in A coordinates) relative to A.
    pub fn translation(r: Vector3<f64>) -> Self {
        Self { E: Matrix3::identity(), r }
    }

    /// Composition `X_CA = self · X_BA` where `self = X_CB`.
    #[inline]
    pub fn compose(&self, X_BA: &Transform) -> Transform {
        Transform { E: mul3(&self.E, &X_BA.E), r: add3(X_BA.r, tr_mul3v(&X_BA.E, &self.r)) }
    }

    /// `X_AB`, the inverse.
    #[inline]
    pub fn inverse(&self) -> Transform {
        Transform { E: self.E.transpose(), r: -(self.E * self.r) }
    }

    /// `X m`: a motion vector from A to B coordinates.
    #[inline]
    pub fn apply_motion(&self, m: &Vector6<f64>) -> Vector6<f64> {
        let w = ang(m);
        let v = lin(m);
        join(mul3v(&self.E, &w), mul3v(&self.E, &sub3(v, cross3(&self.r, &w))))
    }

    /// `X⁻¹ m`: a motion vector from B to A coordinates.
    #[inline]
    pub fn inv_apply_motion(&self, m: &Vector6<f64>) -> Vector6<f64> {
        let w = tr_mul3v(&self.E, &ang(m));
        let v = tr_mul3v(&self.E, &lin(m));
        join(w, add3(v, cross3(&self.r, &w)))
    }

    /// `Xᵀ f`: a force vector from B to A coordinates.
    #[inline]
    pub fn tr_apply_force(&self, f: &Vector6<f64>) -> Vector6<f64> {
        let n = tr_mul3v(&self.E, &ang(f));
        let fl = tr_mul3v(&self.E, &lin(f));
        join(add3(n, cross3(&self.r, &fl)), fl)
    }

    /// The 6×6 motion transform matrix (for tests and reports).
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let mut X = Matrix6::zeros();
        X.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.E);
        X.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.E);
        X.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-self.E * skew(&self.r)));
        X
    }

    /// Map a point given in A coordinates to B coordinates.
    #[inline]
    pub fn transform_point(&self, p_A: &Vector3<f64>) -> Vector3<f64> {
        self.E * (p_A - self.r)
    }
}

/// A rigid body's spatial inertia about its frame origin, in Featherstone's
/// compact form: mass `m`, first moment `h = m c` and rotational inertia
/// `I` about the frame origin (not the centre of mass).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialInertia {
    pub m: f64,
    pub h: Vector3<f64>,
    pub I: Matrix3<f64>,
}

impl Default for SpatialInertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl SpatialInertia {
    pub fn zero() -> Self {
        Self { m: 0.0, h: Vector3::zeros(), I: Matrix3::zeros() }
    }

    /// From mass, centre of mass `c` and rotational inertia about the CoM `I_c`.
    pub fn from_com(m: f64, c: &Vector3<f64>, I_c: &Matrix3<f64>) -> Self {
        let cx = skew(c);
        Self { m, h: m * c, I: I_c - m * cx * cx }
    }

    /// Centre of mass (the origin if massless).
    pub fn com(&self) -> Vector3<f64> {
        if self.m > 0.0 {
            self.h / self.m
        } else {
            Vector3::zeros()
        }
    }

    /// Rotational inertia about the centre of mass.
    pub fn inertia_about_com(&self) -> Matrix3<f64> {
        let c = self.com();
        let cx = skew(&c);
        self.I + self.m * cx * cx
    }

    /// `I m`: the momentum of a body moving with spatial velocity `m`.
    #[inline]
    pub fn mul_motion(&self, m: &Vector6<f64>) -> Vector6<f64> {
        join(self.mul_motion_angular(m), self.mul_motion_linear(m))
    }

    /// The angular half of [`Self::mul_motion`], `I ω + h × v` (the same operations).
    #[inline(always)]
    pub fn mul_motion_angular(&self, m: &Vector6<f64>) -> Vector3<f64> {
        add3(mul3v(&self.I, &ang(m)), cross3(&self.h, &lin(m)))
    }

    /// The linear half of [`Self::mul_motion`], `m v − h × ω` (the same operations).
    #[inline(always)]
    pub fn mul_motion_linear(&self, m: &Vector6<f64>) -> Vector3<f64> {
        let (w, v) = (ang(m), lin(m));
        let hw = cross3(&self.h, &w);
        Vector3::new(self.m * v.x - hw.x, self.m * v.y - hw.y, self.m * v.z - hw.z)
    }

    /// `Xᵀ I X`: this inertia, given in B coordinates, expressed in A
    /// coordinates, where `X = X_BA` (Featherstone Table 2.8).
    #[inline]
    pub fn transform_to_parent(&self, X: &Transform) -> SpatialInertia {
        // With y = Eᵀh and h' = y + m r: I' = Eᵀ I E − r× y× − h'× r×, and
        // a× b× = b aᵀ − (a·b) 1 turns the two skew products into outer products.
        let y = tr_mul3v(&X.E, &self.h);
        let r = X.r;
        let h = Vector3::new(y.x + self.m * r.x, y.y + self.m * r.y, y.z + self.m * r.z);
        let IE = mul3(&self.I, &X.E);
        let d = r.dot(&y) + h.dot(&r);
        let I = Matrix3::from_fn(|i, j| {
            let rot = X.E[(0, i)] * IE[(0, j)] + X.E[(1, i)] * IE[(1, j)] + X.E[(2, i)] * IE[(2, j)];
            rot - y[i] * r[j] - r[i] * h[j] + if i == j { d } else { 0.0 }
        });
        SpatialInertia { m: self.m, h, I }
    }

    /// The 6×6 matrix.
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let hx = skew(&self.h);
        let mut M = Matrix6::zeros();
        M.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.I);
        M.fixed_view_mut::<3, 3>(0, 3).copy_from(&hx);
        M.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-hx));
        M.fixed_view_mut::<3, 3>(3, 3).copy_from(&(Matrix3::identity() * self.m));
        M
    }
}

impl std::ops::Add for SpatialInertia {
    type Output = SpatialInertia;
    fn add(self, o: SpatialInertia) -> SpatialInertia {
        SpatialInertia { m: self.m + o.m, h: self.h + o.h, I: self.I + o.I }
    }
}

impl std::ops::AddAssign for SpatialInertia {
    fn add_assign(&mut self, o: SpatialInertia) {
        self.m += o.m;
        self.h += o.h;
        self.I += o.I;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn sample_transform() -> Transform {
        let axis = Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8));
        Transform::rotation(&axis, 0.7).compose(&Transform::translation(Vector3::new(0.1, -0.2, 0.35)))
    }

    #[test]
    fn transforms_match_their_matrices() {
        let X = sample_transform();
        let m = Vector6::new(0.1, 0.2, -0.3, 0.5, -0.4, 0.9);
        let M = X.to_matrix();
        assert!((X.apply_motion(&m) - M * m).norm() < 1e-14);
        assert!((X.inv_apply_motion(&m) - M.try_inverse().unwrap() * m).norm() < 1e-14);
        assert!((X.tr_apply_force(&m) - M.transpose() * m).norm() < 1e-14);
        let Y = X.compose(&X.inverse());
        assert!((Y.E - Matrix3::identity()).norm() < 1e-14 && Y.r.norm() < 1e-14);
        let Z = X.compose(&sample_transform().inverse().compose(&X));
        assert!((Z.to_matrix() - M * M.try_inverse().unwrap() * M).norm() < 1e-13);
    }

    #[test]
    fn inertia_transform_matches_matrix_form() {
        let X = sample_transform();
        let Ic = Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.25, 0.03, -0.02, 0.03, 0.2);
        let I = SpatialInertia::from_com(2.5, &Vector3::new(0.1, 0.05, -0.2), &Ic);
        let M = X.to_matrix();
        let expected = M.transpose() * I.to_matrix() * M;
        assert!((I.transform_to_parent(&X).to_matrix() - expected).norm() < 1e-13);
        let m = Vector6::new(0.1, 0.2, -0.3, 0.5, -0.4, 0.9);
        assert!((I.mul_motion(&m) - I.to_matrix() * m).norm() < 1e-14);
        assert!((I.inertia_about_com() - Ic).norm() < 1e-14);
    }

    #[test]
    fn rotation_is_bitwise_nalgebras_axis_angle() {
        let axes =
            [Vector3::x(), Vector3::y(), Vector3::z(), Vector3::new(0.3, -0.5, 0.8), Vector3::new(-1.0, 2.0, 0.5)];
        for a in axes {
            let axis = Unit::new_normalize(a);
            for angle in [0.0, -0.0, 1e-9, 0.3, -1.2, 3.0, 100.0] {
                let ours = Transform::rotation(&axis, angle).E;
                let theirs = Rotation3::from_axis_angle(&axis, angle).matrix().transpose();
                let bits = |m: &Matrix3<f64>| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&ours), bits(&theirs), "axis {a:?}, angle {angle}");
            }
        }
    }

    #[test]
    fn cross_products_are_dual() {
        let a = Vector6::new(0.1, 0.2, -0.3, 0.5, -0.4, 0.9);
        let b = Vector6::new(-0.7, 0.3, 0.2, 0.1, 0.6, -0.2);
        let f = Vector6::new(0.4, -0.1, 0.8, -0.3, 0.2, 0.5);
        // (a×*)f · b = -f · (a× b)
        assert!((cross_force(&a, &f).dot(&b) + f.dot(&cross_motion(&a, &b))).abs() < 1e-14);
        assert!(cross_motion(&a, &a).norm() < 1e-15);
    }
}
