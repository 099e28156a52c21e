//! Perception (Sec. V-D): point clouds from a depth camera, the table plane, object clusters,
//! dilation by the end-effector's geometry and the unified system-obstacle ellipsoids.
