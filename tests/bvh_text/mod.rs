//! A small BVH the tests write themselves: 28 joints with Mixamo-style names (no prefix),
//! about 160 cm tall, every Kinect joint found, channels Z X Y rotation (root: position
//! too). Shared by the command, input-boundary and fuzz tests.
#![allow(dead_code)]

pub const JOINTS: &[(&str, Option<usize>, [f32; 3])] = &[
    ("Hips", None, [0.0, 95.0, 0.0]),
    ("Spine", Some(0), [0.0, 10.0, 0.0]),
    ("Spine1", Some(1), [0.0, 15.0, 0.0]),
    ("Spine2", Some(2), [0.0, 15.0, 0.0]),
    ("Neck", Some(3), [0.0, 10.0, 0.0]),
    ("Head", Some(4), [0.0, 10.0, 0.0]),
    ("LeftShoulder", Some(3), [4.0, 7.0, 0.0]),
    ("LeftArm", Some(6), [14.0, 0.0, 0.0]),
    ("LeftForeArm", Some(7), [28.0, 0.0, 0.0]),
    ("LeftHand", Some(8), [25.0, 0.0, 0.0]),
    ("LeftHandMiddle1", Some(9), [4.0, 0.0, 0.0]),
    ("LeftHandMiddle3", Some(10), [4.0, 0.0, 0.0]),
    ("LeftHandThumb2", Some(9), [3.0, 0.0, 3.0]),
    ("RightShoulder", Some(3), [-4.0, 7.0, 0.0]),
    ("RightArm", Some(13), [-14.0, 0.0, 0.0]),
    ("RightForeArm", Some(14), [-28.0, 0.0, 0.0]),
    ("RightHand", Some(15), [-25.0, 0.0, 0.0]),
    ("RightHandMiddle1", Some(16), [-4.0, 0.0, 0.0]),
    ("RightHandMiddle3", Some(17), [-4.0, 0.0, 0.0]),
    ("RightHandThumb2", Some(16), [-3.0, 0.0, 3.0]),
    ("LeftUpLeg", Some(0), [9.0, -5.0, 0.0]),
    ("LeftLeg", Some(20), [0.0, -42.0, 0.0]),
    ("LeftFoot", Some(21), [0.0, -42.0, 0.0]),
    ("LeftToeBase", Some(22), [0.0, -5.0, 12.0]),
    ("RightUpLeg", Some(0), [-9.0, -5.0, 0.0]),
    ("RightLeg", Some(24), [0.0, -42.0, 0.0]),
    ("RightFoot", Some(25), [0.0, -42.0, 0.0]),
    ("RightToeBase", Some(26), [0.0, -5.0, 12.0]),
];

/// Channels per motion row: 6 on the root, 3 on every other joint.
pub const CHANNELS: usize = 6 + 3 * (JOINTS.len() - 1);

/// The `HIERARCHY` section.
pub fn hierarchy() -> String {
    fn emit(i: usize, depth: usize, s: &mut String) {
        let pad = "  ".repeat(depth);
        let (name, parent, o) = JOINTS[i];
        let kind = if parent.is_none() { "ROOT" } else { "JOINT" };
        s.push_str(&format!("{pad}{kind} {name}\n{pad}{{\n"));
        s.push_str(&format!("{pad}  OFFSET {} {} {}\n", o[0], o[1], o[2]));
        s.push_str(&format!(
            "{pad}  CHANNELS {}\n",
            if parent.is_none() {
                "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
            } else {
                "3 Zrotation Xrotation Yrotation"
            }
        ));
        let children: Vec<usize> = (0..JOINTS.len())
            .filter(|&c| JOINTS[c].1 == Some(i))
            .collect();
        if children.is_empty() {
            s.push_str(&format!(
                "{pad}  End Site\n{pad}  {{\n{pad}    OFFSET 0 5 0\n{pad}  }}\n"
            ));
        }
        for c in children {
            emit(c, depth + 1, s);
        }
        s.push_str(&format!("{pad}}}\n"));
    }
    let mut s = String::from("HIERARCHY\n");
    emit(0, 0, &mut s);
    s
}

/// One motion row: zeros, the root at 95 cm, `set` = (channel index, token) replaced.
pub fn row(set: &[(usize, &str)]) -> String {
    let mut v: Vec<String> = (0..CHANNELS).map(|_| "0".to_string()).collect();
    v[1] = "95".into();
    for (k, t) in set {
        v[*k] = t.to_string();
    }
    v.join(" ") + "\n"
}

/// The whole file: the hierarchy, then `rows` (from [`row`]) at `frame_time` seconds.
pub fn text(frame_time: &str, rows: &[String]) -> String {
    let mut s = hierarchy();
    s.push_str(&format!(
        "MOTION\nFrames: {}\nFrame Time: {frame_time}\n",
        rows.len()
    ));
    rows.iter().for_each(|r| s.push_str(r));
    s
}

/// `frames` rows walking the root 1 cm a frame along z.
pub fn walking(frames: usize) -> Vec<String> {
    (0..frames).map(|f| row(&[(2, &f.to_string())])).collect()
}
