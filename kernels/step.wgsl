// step.wgsl — steps a batch of occupant variants in lockstep, one invocation per variant.
//
// CPU twin: src/solver/dynamics.rs (kinematics, forces, articulated-body algorithm) and
// src/solver/integrate.rs (RK4, shear-anchor slip at the first stage, plausibility check, recording).
// The host (src/solver/gpu/) prepends the generated preamble: the `Header` struct and the `*_FLOATS` /
// `MAX_*` constants, all from the Rust definitions in src/solver/gpu/layout.rs.
//
// Bindings (group 0):
//   0 header    uniform Header                  counts, offsets, step, decimation, limits
//   1 topology  storage array<u32>  read        structure shared by the batch (parents, kinds, element links)
//   2 params    storage array<f32>  read        per-variant values, structure of arrays: [slot * nv + v]
//   3 base      storage array<f32>  read        seat motion samples of this chunk, BASE_FLOATS each
//   4 state     storage array<f32>  read_write  q, qd, z, anchors per variant: [slot * nv + v]
//   5 frames    storage array<f32>  read_write  recorded channels: [(sample * n_channels + ch) * nv + v]
//   6 status    storage array<f32>  read_write  per variant: [0] 0 ok / 1 unstable, [1] time it failed (s)

@group(0) @binding(0) var<uniform> header: Header;
@group(0) @binding(1) var<storage, read> topology: array<u32>;
@group(0) @binding(2) var<storage, read> params: array<f32>;
@group(0) @binding(3) var<storage, read> base: array<f32>;
@group(0) @binding(4) var<storage, read_write> state: array<f32>;
@group(0) @binding(5) var<storage, read_write> frames: array<f32>;
@group(0) @binding(6) var<storage, read_write> status: array<f32>;

struct Inertia { a: mat3x3<f32>, b: mat3x3<f32>, c: mat3x3<f32> }
struct Motion { ang: vec3<f32>, lin: vec3<f32> }
struct Force { ang: vec3<f32>, lin: vec3<f32> }
struct Base { accel: vec3<f32>, ang_vel: vec3<f32>, ang_acc: vec3<f32>, gravity: vec3<f32> }

// Per-variant constants, loaded once.
var<private> l_parent: array<u32, MAX_LINKS>;
var<private> l_kind: array<u32, MAX_LINKS>;
var<private> l_axis: array<vec3<f32>, MAX_LINKS>;
var<private> l_origin: array<vec3<f32>, MAX_LINKS>;
var<private> l_inertia: array<Inertia, MAX_LINKS>;
// Workspace of one evaluation.
var<private> w_e: array<mat3x3<f32>, MAX_LINKS>;
var<private> w_r: array<vec3<f32>, MAX_LINKS>;
var<private> w_rot: array<mat3x3<f32>, MAX_LINKS>;
var<private> w_pos: array<vec3<f32>, MAX_LINKS>;
var<private> w_v: array<Motion, MAX_LINKS>;
var<private> w_c: array<Motion, MAX_LINKS>;
var<private> w_ia: array<Inertia, MAX_LINKS>;
var<private> w_pa: array<Force, MAX_LINKS>;
var<private> w_uvec: array<Force, MAX_LINKS>;
var<private> w_d: array<f32, MAX_LINKS>;
var<private> w_u: array<f32, MAX_LINKS>;
var<private> w_a: array<Motion, MAX_LINKS>;
var<private> w_tau: array<f32, MAX_LINKS>;
var<private> w_fext: array<Force, MAX_LINKS>;
var<private> w_qdd: array<f32, MAX_LINKS>;
var<private> w_cforce: array<vec3<f32>, MAX_CONTACTS>;
// State and RK4 stages.
var<private> s_q: array<f32, MAX_LINKS>;
var<private> s_qd: array<f32, MAX_LINKS>;
var<private> s_z: array<f32, MAX_CONTROLLERS>;
var<private> s_anchor: array<vec3<f32>, MAX_CONTACTS>;
var<private> g_q: array<f32, MAX_LINKS>;
var<private> g_qd: array<f32, MAX_LINKS>;
var<private> g_z: array<f32, MAX_CONTROLLERS>;
var<private> g_anchor: array<vec3<f32>, MAX_CONTACTS>;
var<private> k_q: array<array<f32, MAX_LINKS>, 4>;
var<private> k_qd: array<array<f32, MAX_LINKS>, 4>;
var<private> k_z: array<array<f32, MAX_CONTROLLERS>, 4>;
var<private> p_q: array<f32, MAX_LINKS>;
var<private> p_qd: array<f32, MAX_LINKS>;
var<private> p_z: array<f32, MAX_CONTROLLERS>;
var<private> p_anchor: array<vec3<f32>, MAX_CONTACTS>;
var<private> variant: u32;

fn param(slot: u32) -> f32 { return params[slot * header.n_variants + variant]; }
fn param3(slot: u32) -> vec3<f32> { return vec3<f32>(param(slot), param(slot + 1u), param(slot + 2u)); }
// Rows of a row-major 3×3 in the parameter vector, as a WGSL (column-major) matrix.
fn param_mat(slot: u32) -> mat3x3<f32> { return transpose(mat3x3<f32>(param3(slot), param3(slot + 3u), param3(slot + 6u))); }

fn skew(a: vec3<f32>) -> mat3x3<f32> {
    return mat3x3<f32>(vec3<f32>(0.0, a.z, -a.y), vec3<f32>(-a.z, 0.0, a.x), vec3<f32>(a.y, -a.x, 0.0));
}

fn outer(x: vec3<f32>, y: vec3<f32>) -> mat3x3<f32> { return mat3x3<f32>(x * y.x, x * y.y, x * y.z); }

// Rotation by `q` about the unit `axis` (Rodrigues): child → parent coordinates.
fn rotation(axis: vec3<f32>, q: f32) -> mat3x3<f32> {
    let s = sin(q);
    let c = cos(q);
    let identity = mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
    return identity * c + skew(axis) * s + outer(axis, axis) * (1.0 - c);
}

fn motion_to_child(m: Motion, e: mat3x3<f32>, r: vec3<f32>) -> Motion {
    return Motion(e * m.ang, e * (m.lin - cross(r, m.ang)));
}

fn force_to_parent(f: Force, e: mat3x3<f32>, r: vec3<f32>) -> Force {
    let et = transpose(e);
    let lin = et * f.lin;
    return Force(et * f.ang + cross(r, lin), lin);
}

fn cross_motion(v: Motion, m: Motion) -> Motion {
    return Motion(cross(v.ang, m.ang), cross(v.ang, m.lin) + cross(v.lin, m.ang));
}

fn cross_force(v: Motion, f: Force) -> Force {
    return Force(cross(v.ang, f.ang) + cross(v.lin, f.lin), cross(v.ang, f.lin));
}

fn inertia_mul(i: Inertia, m: Motion) -> Force {
    return Force(i.a * m.ang + i.b * m.lin, transpose(i.b) * m.ang + i.c * m.lin);
}

fn inertia_to_parent(i: Inertia, e: mat3x3<f32>, r: vec3<f32>) -> Inertia {
    let et = transpose(e);
    let a1 = et * i.a * e;
    let b1 = et * i.b * e;
    let c1 = et * i.c * e;
    let rx = skew(r);
    return Inertia(a1 - b1 * rx + rx * transpose(b1) - rx * c1 * rx, b1 + rx * c1, c1);
}

fn load_constants() {
    let n = header.n_links;
    for (var i = 0u; i < n; i++) {
        l_parent[i] = topology[header.topo_links + 2u * i];
        l_kind[i] = topology[header.topo_links + 2u * i + 1u];
        let p = header.param_links + i * LINK_FLOATS;
        l_axis[i] = param3(p);
        l_origin[i] = param3(p + 3u);
        l_inertia[i] = Inertia(param_mat(p + 6u), param_mat(p + 15u), param_mat(p + 24u));
    }
}

fn read_base(k: u32) -> Base {
    let o = k * BASE_FLOATS;
    return Base(
        vec3<f32>(base[o], base[o + 1u], base[o + 2u]),
        vec3<f32>(base[o + 3u], base[o + 4u], base[o + 5u]),
        vec3<f32>(base[o + 6u], base[o + 7u], base[o + 8u]),
        vec3<f32>(base[o + 9u], base[o + 10u], base[o + 11u]),
    );
}

fn lerp_base(a: Base, b: Base) -> Base {
    return Base(
        a.accel + (b.accel - a.accel) * 0.5,
        a.ang_vel + (b.ang_vel - a.ang_vel) * 0.5,
        a.ang_acc + (b.ang_acc - a.ang_acc) * 0.5,
        a.gravity + (b.gravity - a.gravity) * 0.5,
    );
}

// Forward kinematics on the stage state g_q, g_qd (dynamics.rs `kinematics`).
fn kinematics(seat_ang_vel: vec3<f32>) {
    for (var i = 0u; i < header.n_links; i++) {
        let prismatic = (l_kind[i] & 1u) != 0u;
        var e = mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
        var pc = e;
        var r = l_origin[i];
        if prismatic {
            r = l_origin[i] + l_axis[i] * g_q[i];
        } else {
            pc = rotation(l_axis[i], g_q[i]);
            e = transpose(pc);
        }
        var rot_p = mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
        var pos_p = vec3<f32>(0.0);
        var v_p = Motion(seat_ang_vel, vec3<f32>(0.0));
        let p = l_parent[i];
        if p != NO_PARENT {
            rot_p = w_rot[p];
            pos_p = w_pos[p];
            v_p = w_v[p];
        }
        w_rot[i] = rot_p * pc;
        w_pos[i] = pos_p + rot_p * r;
        var vj = Motion(l_axis[i] * g_qd[i], vec3<f32>(0.0));
        if prismatic {
            vj = Motion(vec3<f32>(0.0), l_axis[i] * g_qd[i]);
        }
        let vc = motion_to_child(v_p, e, r);
        let v = Motion(vc.ang + vj.ang, vc.lin + vj.lin);
        w_v[i] = v;
        w_c[i] = cross_motion(v, vj);
        w_e[i] = e;
        w_r[i] = r;
    }
}

// PID and head-in-space torques, contact forces (dynamics.rs `forces`).
fn forces(seat_ang_vel: vec3<f32>, project: bool) {
    for (var i = 0u; i < header.n_links; i++) {
        w_tau[i] = 0.0;
        w_fext[i] = Force(vec3<f32>(0.0), vec3<f32>(0.0));
    }
    for (var k = 0u; k < header.n_controllers; k++) {
        let dof = topology[header.topo_controllers + k];
        let p = header.param_controllers + k * CONTROLLER_FLOATS;
        w_tau[dof] -= param(p + 1u) * (g_q[dof] - param(p)) + param(p + 2u) * g_z[k] + param(p + 3u) * g_qd[dof];
    }
    if header.n_his > 0u {
        let head_omega = w_rot[header.head_link] * w_v[header.head_link].ang;
        for (var k = 0u; k < header.n_his; k++) {
            let dof = topology[header.topo_his + k];
            let axis_seat = w_rot[dof] * l_axis[dof];
            w_tau[dof] -= param(header.param_his + k) * dot(head_omega, axis_seat);
        }
    }
    for (var k = 0u; k < header.n_contacts; k++) {
        let t = header.topo_contacts + TOPO_CONTACT_WORDS * k;
        let link = topology[t];
        let law = topology[t + 2u];
        let surface_link = topology[t + 3u];
        let o = header.param_contacts + k * CONTACT_FLOATS;
        let point = param3(o);
        let stiffness = param(o + 15u);
        let damping = param(o + 16u);
        let rot = w_rot[link];
        let p = w_pos[link] + rot * point;
        let v = w_v[link];
        let v_abs = rot * (v.lin + cross(v.ang, point));
        var v_rel = v_abs - cross(seat_ang_vel, p);
        // The surface in the seat frame (dynamics.rs `surface_at`): fixed for a seat surface, moving with
        // its link for a body–body contact, whose velocity at the contact point is subtracted.
        var normal = param3(o + 3u);
        var t1 = param3(o + 6u);
        var t2 = param3(o + 9u);
        var surface = param3(o + 12u);
        var anchor = g_anchor[k];
        var s_rot = mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
        var s_pos = vec3<f32>(0.0);
        let on_body = surface_link != NO_PARENT;
        if on_body {
            s_rot = w_rot[surface_link];
            s_pos = w_pos[surface_link];
            normal = s_rot * normal;
            t1 = s_rot * t1;
            t2 = s_rot * t2;
            surface = s_pos + s_rot * surface;
            anchor = s_pos + s_rot * anchor;
            let local = transpose(s_rot) * (p - s_pos);
            let vs = w_v[surface_link];
            v_rel -= s_rot * (vs.lin + cross(vs.ang, local)) - cross(seat_ang_vel, p);
        }
        // Bonded (law 3, dynamics.rs): a linear 3-D spring-damper to the surface point, in tension too.
        var force = -(stiffness * (p - surface) + damping * v_rel);
        if law != 3u {
            let depth = dot(surface - p, normal);
            // Foam law (dynamics.rs): exactly k·δ when linear.
            let rate = -dot(v_rel, normal);
            let r = rate * param(o + 22u);
            let elastic = stiffness * depth * (1.0 + param(o + 20u) * depth * depth) * (1.0 + param(o + 21u) * r / sqrt(1.0 + r * r));
            let pushing = max(elastic + damping * rate, 0.0);
            let normal_force = select(0.0, pushing, depth > 0.0);
            force = normal * normal_force;
            let tiny = 1e-12;
            if law == 1u {
                let ks = param(o + 17u);
                let cs = param(o + 18u);
                let limit = param(o + 19u) * normal_force;
                if project {
                    let d = p - anchor;
                    let d1 = dot(d, t1);
                    let d2 = dot(d, t2);
                    let elastic = ks * sqrt(d1 * d1 + d2 * d2);
                    let slide = select(0.0, 1.0 - limit / max(elastic, tiny), elastic > limit);
                    anchor += t1 * (d1 * slide) + t2 * (d2 * slide);
                    g_anchor[k] = select(anchor, transpose(s_rot) * (anchor - s_pos), on_body);
                }
                let d = p - anchor;
                let f1 = -(ks * dot(d, t1) + cs * dot(v_rel, t1));
                let f2 = -(ks * dot(d, t2) + cs * dot(v_rel, t2));
                let magnitude = sqrt(f1 * f1 + f2 * f2);
                let scale = select(1.0, limit / max(magnitude, tiny), magnitude > limit);
                force += (t1 * f1 + t2 * f2) * scale;
            } else if law == 2u {
                let mu = param(o + 17u);
                let ramp = param(o + 18u);
                let v1 = dot(v_rel, t1);
                let v2 = dot(v_rel, t2);
                let speed = sqrt(v1 * v1 + v2 * v2);
                let magnitude = mu * normal_force * min(speed / ramp, 1.0);
                let s = -magnitude / max(speed, tiny);
                force += t1 * (v1 * s) + t2 * (v2 * s);
            }
        }
        w_cforce[k] = force;
        let f_link = transpose(rot) * force;
        w_fext[link] = Force(w_fext[link].ang + cross(point, f_link), w_fext[link].lin + f_link);
        if on_body {
            // The reaction on the surface's body, at the material point under the contact point.
            let f_surface = transpose(s_rot) * (-force);
            let at = transpose(s_rot) * (p - s_pos);
            w_fext[surface_link] = Force(w_fext[surface_link].ang + cross(at, f_surface), w_fext[surface_link].lin + f_surface);
        }
    }
}

// Featherstone's articulated-body algorithm (dynamics.rs `accelerations`).
fn accelerations(b: Base) {
    let n = header.n_links;
    for (var i = 0u; i < n; i++) {
        let inertia = l_inertia[i];
        let v = w_v[i];
        w_ia[i] = inertia;
        let cf = cross_force(v, inertia_mul(inertia, v));
        w_pa[i] = Force(cf.ang - w_fext[i].ang, cf.lin - w_fext[i].lin);
    }
    for (var j = 0u; j < n; j++) {
        let i = n - 1u - j;
        let prismatic = (l_kind[i] & 1u) != 0u;
        let ia = w_ia[i];
        let axis = l_axis[i];
        var u_vec: Force;
        var d: f32;
        var s_dot_pa: f32;
        if prismatic {
            u_vec = Force(ia.b * axis, ia.c * axis);
            d = dot(axis, u_vec.lin);
            s_dot_pa = dot(axis, w_pa[i].lin);
        } else {
            u_vec = Force(ia.a * axis, transpose(ia.b) * axis);
            d = dot(axis, u_vec.ang);
            s_dot_pa = dot(axis, w_pa[i].ang);
        }
        let u = w_tau[i] - s_dot_pa;
        w_uvec[i] = u_vec;
        w_d[i] = d;
        w_u[i] = u;
        let p = l_parent[i];
        if p != NO_PARENT {
            let inv_d = 1.0 / d;
            let ua = u_vec.ang * inv_d;
            let ul = u_vec.lin * inv_d;
            let art = Inertia(ia.a - outer(ua, u_vec.ang), ia.b - outer(ua, u_vec.lin), ia.c - outer(ul, u_vec.lin));
            let ic = inertia_mul(art, w_c[i]);
            let pa_art = Force(w_pa[i].ang + ic.ang + u_vec.ang * (u * inv_d), w_pa[i].lin + ic.lin + u_vec.lin * (u * inv_d));
            let ip = inertia_to_parent(art, w_e[i], w_r[i]);
            let pp = force_to_parent(pa_art, w_e[i], w_r[i]);
            w_ia[p] = Inertia(w_ia[p].a + ip.a, w_ia[p].b + ip.b, w_ia[p].c + ip.c);
            w_pa[p] = Force(w_pa[p].ang + pp.ang, w_pa[p].lin + pp.lin);
        }
    }
    let a_base = Motion(b.ang_acc, b.accel - b.gravity);
    for (var i = 0u; i < n; i++) {
        var a_p = a_base;
        let p = l_parent[i];
        if p != NO_PARENT {
            a_p = w_a[p];
        }
        let ac = motion_to_child(a_p, w_e[i], w_r[i]);
        let a1 = Motion(ac.ang + w_c[i].ang, ac.lin + w_c[i].lin);
        let qdd = (w_u[i] - (dot(a1.ang, w_uvec[i].ang) + dot(a1.lin, w_uvec[i].lin))) / w_d[i];
        w_qdd[i] = qdd;
        if (l_kind[i] & 1u) != 0u {
            w_a[i] = Motion(a1.ang, a1.lin + l_axis[i] * qdd);
        } else {
            w_a[i] = Motion(a1.ang + l_axis[i] * qdd, a1.lin);
        }
    }
}

// One derivative evaluation at the stage state into k_*[s].
fn derivative(b: Base, s: u32, project: bool) {
    kinematics(b.ang_vel);
    forces(b.ang_vel, project);
    accelerations(b);
    for (var i = 0u; i < header.n_links; i++) {
        k_q[s][i] = g_qd[i];
        k_qd[s][i] = w_qdd[i];
    }
    for (var k = 0u; k < header.n_controllers; k++) {
        let dof = topology[header.topo_controllers + k];
        let pc = header.param_controllers + k * CONTROLLER_FLOATS;
        k_z[s][k] = g_q[dof] - param(pc) - param(pc + 4u) * g_z[k];
    }
}

fn roll_pitch_yaw(m: mat3x3<f32>) -> vec3<f32> {
    // m[col][row]: the CPU's m[2][0] (row 2, column 0) is m[0][2] here.
    let pitch = asin(clamp(-m[0][2], -1.0, 1.0));
    let roll = atan2(m[1][2], m[2][2]);
    let yaw = atan2(m[0][1], m[0][0]);
    return vec3<f32>(roll, pitch, yaw);
}

fn put(sample: u32, ch: u32, value: f32) {
    frames[(sample * header.n_channels + ch) * header.n_variants + variant] = value;
}

// One recorded frame from the workspace of a full evaluation (state.rs `write_frames`).
fn write_frame(sample: u32, b: Base) {
    var ch = 0u;
    for (var k = 0u; k < header.n_sensors; k++) {
        let link = topology[header.topo_sensors + k];
        let point = param3(header.param_sensors + 3u * k);
        let v = w_v[link];
        let a = w_a[link];
        let a_pt = a.lin + cross(v.ang, v.lin) + cross(a.ang, point) + cross(v.ang, cross(v.ang, point));
        let accel = w_rot[link] * a_pt + b.gravity;
        let omega = w_rot[link] * v.ang;
        let rpy = roll_pitch_yaw(w_rot[link]);
        for (var j = 0u; j < 3u; j++) { put(sample, ch + j, accel[j]); }
        for (var j = 0u; j < 3u; j++) { put(sample, ch + 3u + j, omega[j]); }
        for (var j = 0u; j < 3u; j++) { put(sample, ch + 6u + j, rpy[j]); }
        ch += 9u;
    }
    for (var s = 0u; s < 3u; s++) {
        var total = vec3<f32>(0.0);
        for (var k = 0u; k < header.n_contacts; k++) {
            if topology[header.topo_contacts + TOPO_CONTACT_WORDS * k + 1u] == s {
                total += w_cforce[k];
            }
        }
        for (var j = 0u; j < 3u; j++) { put(sample, ch + j, total[j]); }
        ch += 3u;
    }
    for (var k = 0u; k < header.n_channel_controllers; k++) {
        put(sample, ch + k, w_tau[topology[header.topo_controllers + k]]);
    }
    ch += header.n_channel_controllers;
    for (var k = 0u; k < header.n_channel_controllers; k++) {
        put(sample, ch + k, g_qd[topology[header.topo_controllers + k]]);
    }
}

fn slot_q(i: u32) -> u32 { return i; }
fn slot_qd(i: u32) -> u32 { return header.n_links + i; }
fn slot_z(k: u32) -> u32 { return 2u * header.n_links + k; }
fn slot_anchor(k: u32) -> u32 { return 2u * header.n_links + header.n_controllers + 3u * k; }
fn st(slot: u32) -> u32 { return slot * header.n_variants + variant; }

fn implausible() -> bool {
    var bad = false;
    for (var i = 0u; i < header.n_links; i++) {
        let nominal = param(header.param_nominal + i);
        var limit = header.max_rotation_rad;
        if (l_kind[i] & 1u) != 0u {
            limit = header.max_translation_m;
        }
        // `limit > x` is false for NaN: a non-finite state is flagged too.
        bad = bad || !(limit > abs(s_q[i] - nominal)) || !(1e6 > abs(s_qd[i]));
    }
    return bad;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    variant = id.x;
    if variant >= header.n_variants {
        return;
    }
    if status[2u * variant] != 0.0 {
        return;
    }
    load_constants();
    let n = header.n_links;
    let nc = header.n_controllers;
    for (var i = 0u; i < n; i++) {
        s_q[i] = state[st(slot_q(i))];
        s_qd[i] = state[st(slot_qd(i))];
    }
    for (var k = 0u; k < nc; k++) {
        s_z[k] = state[st(slot_z(k))];
    }
    for (var k = 0u; k < header.n_contacts; k++) {
        let o = slot_anchor(k);
        s_anchor[k] = vec3<f32>(state[st(o)], state[st(o + 1u)], state[st(o + 2u)]);
    }
    let h = header.time_step_s;
    for (var step = 0u; step < header.steps; step++) {
        let b0 = read_base(step);
        let b1 = read_base(step + 1u);
        let bm = lerp_base(b0, b1);
        // Stage 1 on the state itself (anchors slip here, once per step).
        for (var i = 0u; i < n; i++) { g_q[i] = s_q[i]; g_qd[i] = s_qd[i]; }
        for (var k = 0u; k < nc; k++) { g_z[k] = s_z[k]; }
        for (var k = 0u; k < header.n_contacts; k++) { g_anchor[k] = s_anchor[k]; }
        derivative(b0, 0u, true);
        for (var k = 0u; k < header.n_contacts; k++) { s_anchor[k] = g_anchor[k]; }
        let global_step = header.first_step + step;
        if global_step % header.decimation == 0u {
            write_frame(global_step / header.decimation - header.first_sample, b0);
        }
        for (var i = 0u; i < n; i++) { p_q[i] = s_q[i]; p_qd[i] = s_qd[i]; }
        for (var k = 0u; k < nc; k++) { p_z[k] = s_z[k]; }
        for (var k = 0u; k < header.n_contacts; k++) { p_anchor[k] = s_anchor[k]; }
        for (var s = 1u; s < 4u; s++) {
            var f = h * 0.5;
            var b = bm;
            if s == 3u {
                f = h;
                b = b1;
            }
            for (var i = 0u; i < n; i++) {
                g_q[i] = s_q[i] + f * k_q[s - 1u][i];
                g_qd[i] = s_qd[i] + f * k_qd[s - 1u][i];
            }
            for (var k = 0u; k < nc; k++) { g_z[k] = s_z[k] + f * k_z[s - 1u][k]; }
            for (var k = 0u; k < header.n_contacts; k++) { g_anchor[k] = s_anchor[k]; }
            derivative(b, s, false);
        }
        let sixth = 1.0 / 6.0;
        for (var i = 0u; i < n; i++) {
            s_q[i] += h * sixth * (k_q[0][i] + 2.0 * k_q[1][i] + 2.0 * k_q[2][i] + k_q[3][i]);
            s_qd[i] += h * sixth * (k_qd[0][i] + 2.0 * k_qd[1][i] + 2.0 * k_qd[2][i] + k_qd[3][i]);
        }
        for (var k = 0u; k < nc; k++) {
            s_z[k] += h * sixth * (k_z[0][k] + 2.0 * k_z[1][k] + 2.0 * k_z[2][k] + k_z[3][k]);
        }
        if implausible() {
            status[2u * variant] = 1.0;
            status[2u * variant + 1u] = f32(global_step + 1u) * h;
            for (var i = 0u; i < n; i++) { s_q[i] = p_q[i]; s_qd[i] = p_qd[i]; }
            for (var k = 0u; k < nc; k++) { s_z[k] = p_z[k]; }
            for (var k = 0u; k < header.n_contacts; k++) { s_anchor[k] = p_anchor[k]; }
            break;
        }
    }
    for (var i = 0u; i < n; i++) {
        state[st(slot_q(i))] = s_q[i];
        state[st(slot_qd(i))] = s_qd[i];
    }
    for (var k = 0u; k < nc; k++) {
        state[st(slot_z(k))] = s_z[k];
    }
    for (var k = 0u; k < header.n_contacts; k++) {
        let o = slot_anchor(k);
        state[st(o)] = s_anchor[k].x;
        state[st(o + 1u)] = s_anchor[k].y;
        state[st(o + 2u)] = s_anchor[k].z;
    }
}
