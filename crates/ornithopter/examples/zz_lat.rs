use ornithopter::sim::batch::vmath::atan2_poly;
use std::hint::black_box;
#[target_feature(enable = "avx2,fma")]
unsafe fn chain(n: usize, mut x: f64) -> f64 {
    for _ in 0..n {
        x = atan2_poly::<true>(x + 0.3, 1.1);
    }
    x
}
#[target_feature(enable = "avx2,fma")]
unsafe fn chain_libm(n: usize, mut x: f64) -> f64 {
    for _ in 0..n {
        x = (x + 0.3).atan2(1.1);
    }
    x
}
fn main() {
    let n = 20_000_000;
    for _ in 0..3 {
        let t = std::time::Instant::now();
        let r = unsafe { chain(n, black_box(0.1)) };
        let a = t.elapsed().as_secs_f64() / n as f64 * 1e9;
        let t = std::time::Instant::now();
        let r2 = unsafe { chain_libm(n, black_box(0.1)) };
        let b = t.elapsed().as_secs_f64() / n as f64 * 1e9;
        println!("poly {a:.2} ns/call, libm {b:.2} ns/call ({r} {r2})");
    }
}
