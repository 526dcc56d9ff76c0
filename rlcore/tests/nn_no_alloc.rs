//! Forward and backward passes, and Adam steps, allocate nothing once warmed
//! up: a counting global allocator watches them at batch 32 and batch 1.

use rlcore::nn::{Adam, AdamConfig, Init, Mlp, Mode, Workspace};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn dqn_sized_passes_do_not_allocate_after_warm_up() {
    let net = Mlp::new(&[6, 256, 256, 3], false, 0.4).unwrap();
    let mut rng = rlcore::rng::seeded(1);
    let mut params = vec![0.0; net.n_params()];
    net.init_params(&mut params, Init::XavierNormal, &mut rng);
    let mut grads = vec![0.0; net.n_params()];
    let mut opt = Adam::new(net.n_params(), AdamConfig { max_grad_norm: Some(10.0), ..AdamConfig::default() });
    let mut ws = Workspace::default();
    let x32 = vec![0.1f32; 6 * 32];
    let d32 = vec![0.01f32; 3 * 32];
    let x1 = vec![0.2f32; 6];
    let d1 = vec![0.01f32; 3];

    let mut round = |count: bool| {
        let before = ALLOCS.load(Ordering::Relaxed);
        for (x, d, b) in [(&x32, &d32, 32), (&x1, &d1, 1)] {
            net.forward(&params, x, b, &mut ws, Mode::Train(&mut rng));
            net.backward(&params, &mut ws, d, &mut grads);
            net.forward(&params, x, b, &mut ws, Mode::Eval);
            opt.step(&mut params, &mut grads);
        }
        if count {
            assert_eq!(ALLOCS.load(Ordering::Relaxed) - before, 0, "allocations after warm-up");
        }
    };
    round(false);
    for _ in 0..5 {
        round(true);
    }
}
