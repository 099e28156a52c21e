//! Geometry (Sec. IV-A, IV-B): ellipsoids and superquadrics with a pose, their fit to point
//! clouds (eq. 11), exact distances, projections and the P-plane section descriptor.

mod distance;
pub mod ellipse;
pub mod ellipsoid;
pub mod fit;
pub mod plane;
mod projection;
pub mod section;
pub mod superquadric;
