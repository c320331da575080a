// One shader for scene and overlay. kind 0: lit world-space triangle; 1: unlit world-space;
// 2: overlay, position already in normalised device coordinates.
struct Globals {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    // x: 1 = lighting on
    params: vec4<f32>,
};
@group(0) @binding(0) var<uniform> g: Globals;

struct VIn {
    @location(0) pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
    @location(3) kind: f32,
};
struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
    @location(3) @interpolate(flat) kind: f32,
};

@vertex
fn vs(v: VIn) -> VOut {
    var o: VOut;
    if (v.kind > 1.5) {
        o.clip = vec4<f32>(v.pos.xy, 0.0, 1.0);
    } else {
        o.clip = g.view_proj * vec4<f32>(v.pos, 1.0);
    }
    o.world = v.pos;
    o.normal = v.normal;
    o.color = v.color;
    o.kind = v.kind;
    return o;
}

@fragment
fn fs(i: VOut) -> @location(0) vec4<f32> {
    if (i.kind > 0.5 || g.params.x < 0.5) {
        return vec4<f32>(i.color, 1.0);
    }
    var n = normalize(i.normal);
    let v = normalize(g.eye.xyz - i.world);
    // Two-sided: cloth is seen from inside at the hem and the neck.
    if (dot(n, v) < 0.0) {
        n = -n;
    }
    let key = normalize(vec3<f32>(0.45, 0.8, 0.55));
    let fill = normalize(vec3<f32>(-0.6, 0.25, 0.45));
    let diffuse = max(dot(n, key), 0.0) * 0.72 + max(dot(n, fill), 0.0) * 0.22;
    let ambient = mix(0.14, 0.30, n.y * 0.5 + 0.5);
    let h = normalize(key + v);
    let spec = pow(max(dot(n, h), 0.0), 40.0) * 0.10;
    return vec4<f32>(i.color * (ambient + diffuse) + vec3<f32>(spec), 1.0);
}
