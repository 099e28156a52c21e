//! `Ik::tick` (link distances included) does not allocate (a counting global allocator,
//! armed on the test's own thread only, so the harness's threads do not count).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{UnitQuaternion, Vector3};
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve_arm::clearance::Table;
use swerve_arm::ik::{Ik, IkOptions, Target};
use swerve_arm::panda::panda;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_tick_does_not_allocate() {
    let robot = panda().unwrap();
    let mut q = robot.named_pose("ready").unwrap();
    let mut ik = Ik::new(&robot, IkOptions::default()).unwrap();
    ik.update(&q);
    let start = ik.tool_position();
    let rotation: UnitQuaternion<f64> = ik.kinematics().tcp().rotation;
    let obstacles: Vec<Ellipsoid> = (0..5)
        .map(|i| {
            Ellipsoid::axis_aligned(
                Vector3::new(0.3 + 0.1 * i as f64, 0.2 - 0.1 * i as f64, 0.3),
                Vector3::new(0.05, 0.08, 0.1),
            )
            .unwrap()
        })
        .collect();
    let table = Table::level(0.0);
    // The counter sees this thread's allocations.
    ARMED.with(|a| a.set(true));
    let probe = ALLOCATIONS.load(Ordering::SeqCst);
    drop(std::hint::black_box(Vec::<u8>::with_capacity(8)));
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > probe);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut error: f64 = 0.0;
    for k in 0..500 {
        let target = Target {
            position: start + Vector3::new(0.0, 1e-3 * k as f64, -2e-4 * k as f64),
            rotation,
        };
        let tick = ik.tick(&mut q, &target, &obstacles, Some(&table), 0.005);
        error = error.max(tick.position_error);
    }
    ARMED.with(|a| a.set(false));
    assert_eq!(ALLOCATIONS.load(Ordering::SeqCst), before);
    assert!(error < 1e-3, "{error}");
}
