// ISO 2631-1 weighting and running statistics, one signal per invocation, streamed in chunks of
// samples: weighting.wgsl (included above this file) applied to signals the host writes. The coefficient
// and state layouts are generated from metrics/streaming.rs (the preamble); f32 throughout.
//
// Bindings (group 0):
//   0 params        uniform                  n_signals, n_samples (this chunk's), decay (exp(−dt/τ)), pad
//   1 coefficients  storage array<f32> read  COEFF_FLOATS per signal (metrics/streaming.rs `pack_coefficients`)
//   2 signals       storage array<f32> read  [sample * n_signals + signal], this chunk's samples
//   3 state         storage array<f32> rw    [slot * n_signals + signal], ACC_FLOATS slots per signal

// `Params` and the bindings above are declared in the generated preamble (solver/gpu/iso2631.rs).

fn weighting_coeff(signal: u32, k: u32) -> f32 {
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
    var q: array<f32, ACC_SECTION_FLOATS>;
    for (var k = 0u; k < ACC_SECTION_FLOATS; k++) { q[k] = state[slot(ACC_SECTIONS + k, s)]; }
    var fir: array<f32, FIR_HISTORY>;
    for (var k = 0u; k < FIR_HISTORY; k++) { fir[k] = state[slot(ACC_FIR + k, s)]; }
    var acc = Acc(
        state[slot(ACC_SUM_SQ, s)],
        state[slot(ACC_SUM_SQ_C, s)],
        state[slot(ACC_SUM_4TH, s)],
        state[slot(ACC_SUM_4TH_C, s)],
        state[slot(ACC_PEAK, s)],
        state[slot(ACC_EXP_SQ, s)],
        state[slot(ACC_MTVV_EXP, s)],
    );
    for (var i = 0u; i < params.n_samples; i++) {
        let a = weigh(s, signals[i * params.n_signals + s], &q, &fir);
        acc = accumulate(acc, a, params.decay);
    }
    for (var k = 0u; k < ACC_SECTION_FLOATS; k++) { state[slot(ACC_SECTIONS + k, s)] = q[k]; }
    for (var k = 0u; k < FIR_HISTORY; k++) { state[slot(ACC_FIR + k, s)] = fir[k]; }
    state[slot(ACC_SUM_SQ, s)] = acc.sum_sq;
    state[slot(ACC_SUM_SQ_C, s)] = acc.sum_sq_c;
    state[slot(ACC_SUM_4TH, s)] = acc.sum_4th;
    state[slot(ACC_SUM_4TH_C, s)] = acc.sum_4th_c;
    state[slot(ACC_PEAK, s)] = acc.peak;
    state[slot(ACC_EXP_SQ, s)] = acc.exp_sq;
    state[slot(ACC_MTVV_EXP, s)] = acc.mtvv;
}
