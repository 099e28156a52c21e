//! The step-wise controller in a control loop: no allocation per tick, obstacles that move
//! between ticks, measured states, agreement with the whole-trajectory rollout.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::Vector3;
use swerve::action::controller::Controller;
use swerve::action::coupling::{Composition, DeadZoneFree, HeadingGuidance, ObstacleCoupling};
use swerve::action::dmp::{Dmp, DmpParams};

/// Counts the allocations made by the current thread.
struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

fn pair(obstacle: Vector3<f64>) -> ObstacleCoupling {
    ObstacleCoupling {
        avoidance: DeadZoneFree::new(obstacle, 20.0, 1.0, 5.0).unwrap(),
        guidance: Some(HeadingGuidance::new(obstacle, Vector3::z(), 5.0, 5.0).unwrap()),
        reach: None,
    }
}

#[test]
fn a_control_loop_with_moving_obstacles_never_allocates_and_avoids_them() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let (start, goal) = (Vector3::new(0.2, -0.1, 0.3), Vector3::new(1.0, 0.5, 0.3));
    let mut controller = Controller::new(dmp.clone(), &start, &goal, 1.2).unwrap();
    let frame = *controller.frame();
    let mut coupling = Composition::with_capacity(4);
    // Two obstacles drifting across the baseline, in world coordinates.
    let world_obstacle = |i: usize, t: f64| {
        let along = start + (goal - start) * (0.35 + 0.3 * i as f64);
        along + Vector3::new(0.0, 0.0, 0.05 * (t - 1.0)) * (i as f64 + 1.0)
    };
    let mut measured = None;
    let mut closest = [f64::INFINITY; 2];
    let before = allocations();
    let mut ticks = 0;
    loop {
        let t = controller.time();
        // Update the composition in place each tick: replace the terms, then move one.
        coupling
            .replace((0..2).map(|i| pair(frame.to_local_point(&world_obstacle(i, t)))))
            .unwrap();
        coupling.terms_mut()[1]
            .avoidance
            .set_parameters(25.0, 1.0, 5.0)
            .unwrap();
        let state = controller.step(measured, &coupling).unwrap();
        // The robot tracks the command with a small lag on every other tick.
        measured = (ticks % 2 == 0).then(|| (state.position, state.velocity * 0.99));
        for (i, c) in closest.iter_mut().enumerate() {
            *c = c.min((state.position - world_obstacle(i, state.time)).norm());
        }
        ticks += 1;
        if state.done && state.time >= 2.0 * 1.2 * dmp.duration() {
            break;
        }
    }
    assert_eq!(allocations() - before, 0, "allocations in {ticks} ticks");
    for c in closest {
        assert!(c > 0.08, "clearance {c} m");
    }
    let final_position = controller
        .frame()
        .to_world_point(&controller.local_state().y);
    assert!((final_position - goal).norm() < 2e-3);
}

#[test]
fn a_full_composition_refuses_more_obstacles_without_allocating() {
    let mut coupling = Composition::with_capacity(1);
    coupling.push(pair(Vector3::x())).unwrap();
    // The error path builds its message (that allocates); the storage does not grow.
    assert!(coupling.push(pair(Vector3::y())).is_err());
    assert_eq!(coupling.capacity(), 1);
    assert_eq!(coupling.len(), 1);
}
