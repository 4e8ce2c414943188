// weighting.wgsl — ISO 2631-1 frequency weighting and running statistics of one sample, shared by
// iso2631.wgsl (signals streamed in from the host) and step.wgsl (the occupant's sensors as they are
// stepped): the GPU form of metrics/weighting.rs (`FilterState::step`) and metrics/iso2631.rs
// (`VibrationAccumulator::push`), in f32. The including kernel defines
// `weighting_coeff(signal, k) -> f32`, the k-th of signal's COEFF_FLOATS coefficients (layout in
// metrics/streaming.rs `pack_coefficients`).

// The running statistics of one weighted signal (slots ACC_SUM_SQ … ACC_MTVV_EXP). The sums carry a
// Kahan compensation: a kernel adds one sample at a time over minutes of signal.
struct Acc {
    sum_sq: f32,
    sum_sq_c: f32,
    sum_4th: f32,
    sum_4th_c: f32,
    peak: f32,
    exp_sq: f32,
    mtvv: f32,
}

// One sample `x` of signal `s` through its state-variable sections (trapezoidal integrators, weighting.rs
// `Section`) and its FIR correction; `q` and `fir` are the signal's filter state.
fn weigh(s: u32, x: f32, q: ptr<function, array<f32, ACC_SECTION_FLOATS>>, fir: ptr<function, array<f32, FIR_HISTORY>>) -> f32 {
    let n_sections = u32(weighting_coeff(s, 0u));
    var v = x;
    for (var j = 0u; j < n_sections; j++) {
        let c = 1u + 5u * j;
        let g = weighting_coeff(s, c);
        let k = weighting_coeff(s, c + 1u);
        let hp = (v - (g + k) * (*q)[2u * j] - (*q)[2u * j + 1u]) / (1.0 + g * (g + k));
        let v1 = g * hp;
        let bp = v1 + (*q)[2u * j];
        (*q)[2u * j] = bp + v1;
        let v2 = g * bp;
        let lp = v2 + (*q)[2u * j + 1u];
        (*q)[2u * j + 1u] = lp + v2;
        v = weighting_coeff(s, c + 2u) * hp + weighting_coeff(s, c + 3u) * bp + weighting_coeff(s, c + 4u) * lp;
    }
    let t = 1u + 5u * MAX_SECTIONS;
    var a = weighting_coeff(s, t) * v;
    for (var k = 0u; k < FIR_HISTORY; k++) {
        a += weighting_coeff(s, t + 1u + k) * (*fir)[k];
    }
    for (var k = FIR_HISTORY - 1u; k > 0u; k--) {
        (*fir)[k] = (*fir)[k - 1u];
    }
    (*fir)[0] = v;
    return a;
}

// `sum + x` with Kahan's compensation `c`: (new sum, new compensation).
fn kahan_add(sum: f32, c: f32, x: f32) -> vec2<f32> {
    let y = x - c;
    let t = sum + y;
    return vec2<f32>(t, (t - sum) - y);
}

// Adds one weighted sample `a`; `decay` is exp(−dt/τ) of the exponential running r.m.s. (ISO 2631-1 Eq. 5).
fn accumulate(acc: Acc, a: f32, decay: f32) -> Acc {
    var r = acc;
    let a2 = a * a;
    let s2 = kahan_add(r.sum_sq, r.sum_sq_c, a2);
    r.sum_sq = s2.x;
    r.sum_sq_c = s2.y;
    let s4 = kahan_add(r.sum_4th, r.sum_4th_c, a2 * a2);
    r.sum_4th = s4.x;
    r.sum_4th_c = s4.y;
    r.peak = max(r.peak, abs(a));
    r.exp_sq = decay * r.exp_sq + (1.0 - decay) * a2;
    r.mtvv = max(r.mtvv, r.exp_sq);
    return r;
}
