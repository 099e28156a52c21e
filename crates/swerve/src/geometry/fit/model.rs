//! The model a shape fit adjusts (Sec. IV-B): a shape in its own frame ([`LocalShape`], one
//! implementation per file beside this one) placed by a centre and a rotation. Eq. (11)
//! minimises over the shape `lambda` only and leaves the pose implicit; here the pose is
//! fitted too, its rotation perturbed on the right, `R exp([omega]x)` (six pose parameters
//! whatever the shape, no Euler angles and so no gimbal lock).

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::FitCost;

/// The shape part of a model, in its own frame: residual and gradients in the reparametrised
/// shape parameters.
pub(super) trait LocalShape: Copy {
    /// Number of shape parameters.
    const PARAMETERS: usize;
    /// The residual of the local point `q`.
    fn residual(&self, q: &Vector3<f64>, cost: FitCost) -> f64;
    /// The residual, its gradient in `q`, and its gradient in the shape parameters written to
    /// `shape_gradient[..PARAMETERS]`. `root` is the point's slot for warm-starting an exact
    /// distance between iterations (see `Ellipsoid::closest_in_own_frame`).
    fn gradient(
        &self,
        q: &Vector3<f64>,
        cost: FitCost,
        shape_gradient: &mut [f64],
        root: &mut f64,
    ) -> (f64, Vector3<f64>);
    /// The shape moved by `delta` (length `PARAMETERS`) in the reparametrised coordinates.
    fn stepped(&self, delta: &[f64]) -> Self;
    /// The semi-axes `exp(s)`.
    fn semi_axes(&self) -> Vector3<f64>;
}

/// A shape with a pose.
#[derive(Debug, Clone, Copy)]
pub(super) struct Model<S> {
    pub(super) center: Vector3<f64>,
    pub(super) rotation: Matrix3<f64>,
    pub(super) shape: S,
}

impl<S: LocalShape> Model<S> {
    pub(super) const PARAMETERS: usize = 6 + S::PARAMETERS;

    pub(super) fn residual(&self, p: &Vector3<f64>, cost: FitCost) -> f64 {
        self.shape
            .residual(&self.rotation.tr_mul(&(p - self.center)), cost)
    }

    /// The residual and its Jacobian row `[d/dc, d/domega, d/dshape]`, where the rotation is
    /// perturbed as `R exp([omega]x)` (so `dq/domega = [q]x`).
    pub(super) fn jacobian_row(
        &self,
        p: &Vector3<f64>,
        cost: FitCost,
        row: &mut [f64],
        root: &mut f64,
    ) -> f64 {
        let q = self.rotation.tr_mul(&(p - self.center));
        let (r, dq) = self.shape.gradient(&q, cost, &mut row[6..], root);
        let dc = -(self.rotation * dq);
        let domega = dq.cross(&q);
        row[..3].copy_from_slice(dc.as_slice());
        row[3..6].copy_from_slice(domega.as_slice());
        r
    }

    pub(super) fn stepped(&self, delta: &[f64]) -> Self {
        let omega = Vector3::new(delta[3], delta[4], delta[5]);
        Self {
            center: self.center + Vector3::new(delta[0], delta[1], delta[2]),
            rotation: self.rotation * Rotation3::new(omega).matrix(),
            shape: self.shape.stepped(&delta[6..]),
        }
    }
}

impl<S: LocalShape> Model<S> {
    /// Rotation re-orthonormalised by Gram-Schmidt (products of many small rotations drift
    /// by ulps), right-handed by construction.
    pub(super) fn orthonormal_rotation(&self) -> Matrix3<f64> {
        let first = self.rotation.column(0).normalize();
        let second = self.rotation.column(1);
        let second = (second - first * first.dot(&second)).normalize();
        Matrix3::from_columns(&[first, second, first.cross(&second)])
    }

    /// The largest semi-axis.
    pub(super) fn shape_extent(&self) -> f64 {
        self.shape.semi_axes().max()
    }
}

/// Central differences of the residual through `stepped` agree with the analytic Jacobian
/// row `jacobian_row` (relative `tolerance`), at three points around the test pose.
#[cfg(test)]
pub(super) fn check_jacobian<S: LocalShape>(model: Model<S>, cost: FitCost, tolerance: f64) {
    let n = Model::<S>::PARAMETERS;
    for p in [
        Vector3::new(0.31, -0.12, 0.45),
        Vector3::new(0.05, 0.2, 0.1),
        Vector3::new(0.2, 0.02, 0.33),
    ] {
        let mut row = [0.0; 11];
        let mut root = f64::NAN;
        let r = model.jacobian_row(&p, cost, &mut row[..n], &mut root);
        assert!((r - model.residual(&p, cost)).abs() < 1e-15);
        for k in 0..n {
            let h = 1e-6;
            let mut delta = [0.0; 11];
            delta[k] = h;
            let plus = model.stepped(&delta[..n]).residual(&p, cost);
            delta[k] = -h;
            let minus = model.stepped(&delta[..n]).residual(&p, cost);
            let numeric = (plus - minus) / (2.0 * h);
            assert!(
                (numeric - row[k]).abs() <= tolerance * (1.0 + numeric.abs()),
                "{cost:?} parameter {k}: analytic {} numeric {numeric}",
                row[k]
            );
        }
    }
}

/// A pose away from the axes for the Jacobian tests.
#[cfg(test)]
pub(super) fn test_pose() -> (Vector3<f64>, Matrix3<f64>) {
    (
        Vector3::new(0.2, 0.05, 0.3),
        *Rotation3::from_euler_angles(0.3, -0.5, 0.9).matrix(),
    )
}
