"""numpy in and out: what is read in place, and the ValueErrors that say what was expected
when an array is not a C-contiguous float64 array of the expected shape."""

import numpy as np
import pytest
import swerve

SPHERE = swerve.Ellipsoid.sphere([0.1, -0.2, 0.3], 0.25)


def sphere_points(n=500):
    return SPHERE.surface_samples(n)


@pytest.mark.parametrize(
    "call",
    [
        lambda p: swerve.fit_ellipsoid(p),
        lambda p: swerve.fit_superquadric(p),
        lambda p: swerve.perceive(p),
        lambda p: SPHERE.signed_distance(p),
    ],
    ids=["fit_ellipsoid", "fit_superquadric", "perceive", "signed_distance"],
)
def test_bad_point_arrays_are_value_errors_that_say_what_was_expected(call):
    points = sphere_points()
    with pytest.raises(ValueError, match=r"expected a float64 array .*got dtype float32"):
        call(points.astype(np.float32))
    with pytest.raises(ValueError, match=r"expected a float64 array of shape \(N, 3\).*got shape \(500, 2\)"):
        call(np.ascontiguousarray(points[:, :2]))
    with pytest.raises(ValueError, match=r"expected a C-contiguous array"):
        call(np.asfortranarray(points))
    with pytest.raises(ValueError, match=r"expected a C-contiguous array.*strides \[48, 8\]"):
        call(np.repeat(points, 2, axis=0)[::2])
    with pytest.raises(ValueError, match="got dtype int64"):
        call(np.zeros((500, 3), dtype=np.int64))
    with pytest.raises(ValueError, match=">f8"):
        call(points.astype(">f8"))


def test_images_of_points_are_taken_only_where_they_make_sense():
    image = sphere_points(600).reshape(20, 30, 3)
    with pytest.raises(ValueError, match=r"shape \(N, 3\), got shape \(20, 30, 3\)"):
        swerve.fit_ellipsoid(image)
    # perceive takes the organised image and labels every pixel.
    seen = swerve.perceive(image, detect_table=False, ee_box=[0, 0, 0])
    assert seen.labels.shape == (600,) and seen.points.shape == (600, 3)
    with pytest.raises(ValueError, match=r"\(N, 3\) or \(H, W, 3\), got shape \(20, 30, 2\)"):
        swerve.perceive(np.ascontiguousarray(image[..., :2]))


def test_depth_images_must_be_uint16():
    depth = np.full((48, 64), 1000, dtype=np.uint16)
    k = {"fx": 50.0, "fy": 50.0, "cx": 31.5, "cy": 23.5}
    with pytest.raises(ValueError, match=r"expected a uint16 array of shape \(H, W\), got dtype float64"):
        swerve.perceive_depth(depth.astype(float), k)
    with pytest.raises(ValueError, match=r"shape \(H, W\), got shape \(3072,\)"):
        swerve.perceive_depth(depth.ravel(), k)
    with pytest.raises(ValueError, match="intrinsics"):
        swerve.perceive_depth(depth, {"fx": 50.0})


def test_contiguous_row_slices_and_lists_are_accepted():
    points = sphere_points(1000)
    inner = np.vstack([np.zeros((7, 3)), points])[7:]  # a contiguous view at an offset
    fit = swerve.fit_ellipsoid(inner)
    assert np.allclose(fit.ellipsoid.semi_axes, 0.25, atol=1e-6)
    assert np.allclose(fit.ellipsoid.center, [0.1, -0.2, 0.3], atol=1e-6)
    # Lists are converted (one copy).
    assert np.allclose(SPHERE.signed_distance(points[:20].tolist()), 0.0, atol=1e-12)


def test_a_cloud_is_perceived_in_place():
    points = sphere_points(300)
    before = points.copy()
    seen = swerve.perceive(points, detect_table=False)
    assert np.array_equal(points, before)  # read, not written
    # Without a camera pose the perception's points are the input array itself.
    assert np.shares_memory(seen.points, points)
    image = sphere_points(600).reshape(20, 30, 3)
    seen = swerve.perceive(image, detect_table=False)
    assert seen.points.shape == (600, 3) and np.shares_memory(seen.points, image)
    # With one they are moved into the world once, into an array of their own.
    pose = np.eye(4)
    pose[:3, 3] = [1.0, 2.0, 3.0]
    moved = swerve.perceive(points, camera_pose=pose, detect_table=False)
    assert not np.shares_memory(moved.points, points)
    assert np.allclose(moved.points, points + [1.0, 2.0, 3.0], atol=1e-15)
    assert moved.points is moved.points


def test_small_vectors_and_matrices_say_what_was_expected():
    with pytest.raises(ValueError, match=r"invalid ellipsoid centre: expected 3 numbers"):
        swerve.Ellipsoid([0, 0], [1, 1, 1])
    with pytest.raises(ValueError, match=r"invalid ellipsoid rotation: expected a 3 x 3 matrix"):
        swerve.Ellipsoid([0, 0, 0], [1, 1, 1], rotation=np.eye(2))
    with pytest.raises(ValueError, match="ellipsoid rotation"):
        swerve.Ellipsoid([0, 0, 0], [1, 1, 1], rotation=2 * np.eye(3))
    with pytest.raises(ValueError, match=r"camera_pose: the last row must be \[0, 0, 0, 1\]"):
        swerve.perceive(sphere_points(), camera_pose=np.zeros((4, 4)))
    with pytest.raises(ValueError, match=r"camera_pose: expected a 4 x 4"):
        swerve.perceive(sphere_points(), camera_pose=np.eye(3))


def test_results_are_float64_arrays_of_the_documented_shapes():
    plan = swerve.Planner().plan([0, 0, 0], [1, 0, 0], [swerve.Ellipsoid([0.5, 0.02, 0], [0.1, 0.1, 0.1])])
    n = len(plan)
    assert plan.trajectory.shape == (n, 3) and plan.trajectory.dtype == np.float64
    assert plan.times.shape == (n,) and plan.velocities.shape == (n, 3)
    assert plan.frame.shape == (4, 4) and np.allclose(plan.frame[3], [0, 0, 0, 1])
    e = plan.obstacles[0].ellipsoid
    assert e.rotation.shape == (3, 3) and e.quaternion.shape == (4,)
    assert plan.obstacles[0].section.outline(10).shape == (10, 3)
