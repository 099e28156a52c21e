//! `RegressorChain::predict` does not allocate (counting global allocator).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use swerve::decision::Section;
use swerve::decision::regressor_chain::RegressorChain;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn predict_does_not_allocate() {
    let chain = RegressorChain::embedded_default().unwrap();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut sum = 0.0;
    for k in 0..100 {
        let s = (0.03 + 0.002 * k as f64, 0.2 - 0.001 * k as f64);
        sum += chain.predict(Section::from(s), Some(0.15)).unwrap().alpha;
        sum += chain.predict(Section::from(s), None).unwrap().kappa;
    }
    assert_eq!(ALLOCATIONS.load(Ordering::SeqCst), before);
    assert!(sum.is_finite());
}
