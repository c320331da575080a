//! A fast path for the `/pose` JSON messages this project writes itself: a byte scanner
//! for exactly our field order, falling back to serde for anything else (other writers).

use super::*;

struct Cur<'a> {
    b: &'a [u8],
    i: usize,
}

impl<'a> Cur<'a> {
    fn ws(&mut self) {
        while let Some(c) = self.b.get(self.i) {
            if !matches!(c, b' ' | b'\n' | b'\r' | b'\t') {
                break;
            }
            self.i += 1;
        }
    }
    fn eat(&mut self, c: u8) -> Option<()> {
        self.ws();
        (self.b.get(self.i) == Some(&c)).then(|| self.i += 1)
    }
    fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.b.get(self.i).copied()
    }
    fn key(&mut self) -> Option<&'a [u8]> {
        self.eat(b'"')?;
        let start = self.i;
        while *self.b.get(self.i)? != b'"' {
            if self.b[self.i] == b'\\' {
                return None;
            }
            self.i += 1;
        }
        let k = &self.b[start..self.i];
        self.i += 1;
        self.eat(b':')?;
        Some(k)
    }
    fn token(&mut self) -> Option<&'a str> {
        self.ws();
        let start = self.i;
        while let Some(c) = self.b.get(self.i) {
            if !matches!(c, b'0'..=b'9' | b'-' | b'+' | b'.' | b'e' | b'E') {
                break;
            }
            self.i += 1;
        }
        std::str::from_utf8(&self.b[start..self.i]).ok()
    }
    fn null(&mut self) -> bool {
        self.ws();
        if self.b[self.i..].starts_with(b"null") {
            self.i += 4;
            true
        } else {
            false
        }
    }
    fn u64(&mut self) -> Option<u64> {
        self.token()?.parse().ok()
    }
    fn f32_or_nan(&mut self) -> Option<f32> {
        if self.null() {
            return Some(f32::NAN);
        }
        self.f32()
    }
    /// Decimal → f32. Clinger's fast path: up to 15 significant digits and a power of
    /// ten up to 22 are exact in f64, so `m · 10^e` is correctly rounded in f64, and the
    /// shortest f32 representation we write rounds back to the same f32. Anything else
    /// goes to `str::parse`.
    fn f32(&mut self) -> Option<f32> {
        const POW10: [f64; 23] = [
            1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
            1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
        ];
        let tok = self.token()?;
        let b = tok.as_bytes();
        let (neg, mut i) = match b.first()? {
            b'-' => (true, 1),
            _ => (false, 0),
        };
        let mut m: u64 = 0;
        let mut digits = 0;
        let mut exp: i32 = 0;
        let mut any = false;
        while i < b.len() && b[i].is_ascii_digit() {
            m = m * 10 + (b[i] - b'0') as u64;
            digits += (m != 0) as i32;
            any = true;
            i += 1;
        }
        if i < b.len() && b[i] == b'.' {
            i += 1;
            while i < b.len() && b[i].is_ascii_digit() {
                m = m * 10 + (b[i] - b'0') as u64;
                digits += (m != 0) as i32;
                exp -= 1;
                any = true;
                i += 1;
            }
        }
        let simple = any && digits <= 15 && i == b.len();
        if !simple {
            return tok.parse().ok();
        }
        let v = m as f64;
        let v = match exp {
            0 => v,
            e if e < 0 && -e <= 22 => v / POW10[(-e) as usize],
            _ => return tok.parse().ok(),
        };
        let v = v as f32;
        Some(if neg { -v } else { v })
    }
    fn array<const N: usize>(
        &mut self,
        mut item: impl FnMut(&mut Self, usize) -> Option<()>,
    ) -> Option<()> {
        self.eat(b'[')?;
        for k in 0..N {
            if k > 0 {
                self.eat(b',')?;
            }
            item(self, k)?;
        }
        self.eat(b']')
    }
}

pub(super) fn parse(b: &[u8]) -> Option<PoseFrame> {
    let mut c = Cur { b, i: 0 };
    let mut f = PoseFrame::default();
    let mut seen = 0u8;
    c.eat(b'{')?;
    loop {
        let k = c.key()?;
        match k {
            b"seq" => f.seq = c.u64()?,
            b"timestamp_ns" => f.timestamp_ns = c.u64()?,
            b"body_id" => f.body_id = c.u64()?,
            b"positions" => c.array::<JOINT_COUNT>(|c, j| {
                let mut v = [0f32; 3];
                c.array::<3>(|c, a| {
                    v[a] = c.f32_or_nan()?;
                    Some(())
                })?;
                f.joints[j].position = Vec3::from_array(v);
                Some(())
            })?,
            b"orientations" => c.array::<JOINT_COUNT>(|c, j| {
                if c.null() {
                    f.joints[j].orientation = None;
                    return Some(());
                }
                let mut v = [0f32; 4];
                c.array::<4>(|c, a| {
                    v[a] = c.f32()?;
                    Some(())
                })?;
                f.joints[j].orientation = Some(Quat::from_array(v));
                Some(())
            })?,
            b"states" => c.array::<JOINT_COUNT>(|c, j| {
                f.joints[j].state = TrackingState::from_kinect(c.u64()? as i64)?;
                Some(())
            })?,
            _ => return None,
        }
        let bit = match k {
            b"seq" => 1,
            b"timestamp_ns" => 2,
            b"body_id" => 4,
            b"positions" => 8,
            b"orientations" => 16,
            _ => 32,
        };
        if seen & bit != 0 {
            return None;
        }
        seen |= bit;
        match c.peek()? {
            b',' => c.i += 1,
            b'}' => {
                c.i += 1;
                break;
            }
            _ => return None,
        }
    }
    c.ws();
    (seen == 63 && c.i == b.len()).then_some(f)
}
