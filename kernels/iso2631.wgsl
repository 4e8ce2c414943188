// ISO 2631-1 weighting and running statistics, one signal per invocation, streamed in chunks of
// samples: the GPU form of metrics/weighting.rs (`FilterState::step`) and metrics/iso2631.rs
// (`VibrationAccumulator::push`). The coefficient and state layouts are generated from
// metrics/streaming.rs (the preamble above this line); f32 throughout.
//
// Bindings (group 0):
//   0 params        uniform                  n_signals, n_samples (this chunk's), decay (exp(−dt/τ)), pad
//   1 coefficients  storage array<f32> read  COEFF_FLOATS per signal: n_sections, MAX_SECTIONS × (g k m_hp m_bp m_lp), 5 FIR taps
//   2 signals       storage array<f32> read  [sample * n_signals + signal], this chunk's samples
//   3 state         storage array<f32> rw    [slot * n_signals + signal], ACC_FLOATS slots per signal

struct Params {
    n_signals: u32,
    n_samples: u32,
    decay: f32,
    pad: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> coefficients: array<f32>;
@group(0) @binding(2) var<storage, read> signals: array<f32>;
@group(0) @binding(3) var<storage, read_write> state: array<f32>;

fn coeff(signal: u32, k: u32) -> f32 {
    return coefficients[signal * COEFF_FLOATS + k];
}

fn slot(k: u32, signal: u32) -> u32 {
    return k * params.n_signals + signal;
}

@compute @workgroup_size(64)
fn accumulate_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let s = id.x;
    if s >= params.n_signals {
        return;
    }
    let n_sections = u32(coeff(s, 0u));
    var q: array<f32, 8>;
    for (var k = 0u; k < 2u * MAX_SECTIONS; k++) { q[k] = state[slot(ACC_SECTIONS + k, s)]; }
    var fir: array<f32, 4>;
    for (var k = 0u; k < 4u; k++) { fir[k] = state[slot(ACC_FIR + k, s)]; }
    var peak = state[slot(ACC_PEAK, s)];
    var exp_sq = state[slot(ACC_EXP_SQ, s)];
    var mtvv = state[slot(ACC_MTVV_EXP, s)];
    // Chunk-local sums, added to the running totals once: less rounding than adding every sample.
    var sum_sq = 0.0;
    var sum_4th = 0.0;
    for (var i = 0u; i < params.n_samples; i++) {
        var v = signals[i * params.n_signals + s];
        // State-variable sections with trapezoidal integrators (weighting.rs `Section`).
        for (var j = 0u; j < n_sections; j++) {
            let c = 1u + 5u * j;
            let g = coeff(s, c);
            let k = coeff(s, c + 1u);
            let hp = (v - (g + k) * q[2u * j] - q[2u * j + 1u]) / (1.0 + g * (g + k));
            let v1 = g * hp;
            let bp = v1 + q[2u * j];
            q[2u * j] = bp + v1;
            let v2 = g * bp;
            let lp = v2 + q[2u * j + 1u];
            q[2u * j + 1u] = lp + v2;
            v = coeff(s, c + 2u) * hp + coeff(s, c + 3u) * bp + coeff(s, c + 4u) * lp;
        }
        let t = 1u + 5u * MAX_SECTIONS;
        let a = coeff(s, t) * v + coeff(s, t + 1u) * fir[0] + coeff(s, t + 2u) * fir[1] + coeff(s, t + 3u) * fir[2]
            + coeff(s, t + 4u) * fir[3];
        fir[3] = fir[2];
        fir[2] = fir[1];
        fir[1] = fir[0];
        fir[0] = v;
        let a2 = a * a;
        sum_sq += a2;
        sum_4th += a2 * a2;
        peak = max(peak, abs(a));
        exp_sq = params.decay * exp_sq + (1.0 - params.decay) * a2;
        mtvv = max(mtvv, exp_sq);
    }
    for (var k = 0u; k < 2u * MAX_SECTIONS; k++) { state[slot(ACC_SECTIONS + k, s)] = q[k]; }
    for (var k = 0u; k < 4u; k++) { state[slot(ACC_FIR + k, s)] = fir[k]; }
    state[slot(ACC_SUM_SQ, s)] += sum_sq;
    state[slot(ACC_SUM_4TH, s)] += sum_4th;
    state[slot(ACC_PEAK, s)] = peak;
    state[slot(ACC_EXP_SQ, s)] = exp_sq;
    state[slot(ACC_MTVV_EXP, s)] = mtvv;
}
