//! Drawing: the body, the garment (stress map or fabric shading), an optional skeleton
//! overlay, a floor and an on-screen text line (a real font: [`text`]), with wgpu.
//!
//! One [`Renderer`] (init → [`Renderer::resize`] → [`Renderer::update`] →
//! [`Renderer::render`]) serves both the off-screen path (PNG frames, tests, benchmarks)
//! and the kiosk window ([`window::run_window`]), so the golden-image tests cover what the
//! window shows. Frames come in as plain CPU data ([`RenderFrame`]); the transport and the
//! simulator fill it, [`preview`] builds one from the rest skeleton alone.
//!
//! Colours in [`RenderFrame`] are linear RGB (0..1); images are sRGB RGBA8.

pub mod camera;
pub mod gpu;
pub mod gpu_text;
pub mod mesh;
pub mod plotting;
pub mod preview;
pub mod replay;
pub mod sequence;
pub mod sink;
pub mod text;
pub mod window;

pub use camera::{Bounds, Camera};
pub use gpu::{RenderOptions, Renderer};
pub use mesh::SkinnedMesh;

use glam::Vec3;
use std::path::{Path, PathBuf};

/// The acknowledgment the UC Berkeley Garment Library's license asks of every image.
pub const BERKELEY_ACKNOWLEDGMENT: &str =
    "Clothing models obtained from the UC Berkeley Garment Library";

/// Everything that can go wrong while drawing or writing images.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("no graphics adapter found ({0}); on a machine without a GPU install Mesa's CPU drivers (mesa-vulkan-drivers, libegl-mesa0, libgl1-mesa-dri)")]
    NoAdapter(String),
    #[error("could not open a device on adapter `{adapter}`: {reason}")]
    Device { adapter: String, reason: String },
    #[error("window surface: {0}")]
    Surface(String),
    #[error("reading the frame back from the GPU failed: {0}")]
    Readback(String),
    #[error("{what}: {detail}")]
    BadMesh { what: &'static str, detail: String },
    #[error("image size {width}x{height} is not drawable (1..=8192 per side)")]
    BadSize { width: u32, height: u32 },
    #[error("{path}: {reason}")]
    Png { path: PathBuf, reason: String },
    #[error("the picture is blank: {0}")]
    Blank(String),
    #[error("images differ in size: {0}x{1} vs {2}x{3}")]
    SizeMismatch(u32, u32, u32, u32),
    #[error("window: {0}")]
    Window(String),
    // The cause goes through the error chain only (a `{0}` here would print it twice).
    #[error("the avatar to draw")]
    Avatar(#[from] crate::avatar::AvatarError),
    #[error("{path}: cannot {op}")]
    Io {
        path: PathBuf,
        op: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("the draw thread: {0}")]
    Thread(String),
    #[error(transparent)]
    Replay(#[from] crate::recording::sim_output::SimOutputError),
}

pub type Result<T> = std::result::Result<T, RenderError>;

/// A triangle mesh with per-vertex normals (e.g. the skinned avatar). Normals may be
/// empty: they are then computed from the triangles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// How the garment's triangles are coloured.
#[derive(Clone, Debug, PartialEq)]
pub enum GarmentShading {
    /// Per-triangle principal stretches (η1, η2) and the strain limit (e.g. 0.10): drawn
    /// with [`crate::stress_map::stress_color`] when the stress map is on, else as fabric.
    Strain { eta: Vec<[f32; 2]>, limit: f32 },
    /// Ready per-triangle colours (linear RGB).
    Colors(Vec<[f32; 3]>),
    /// One fabric colour (linear RGB).
    Fabric([f32; 3]),
}

/// The simulated garment of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct GarmentData {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    pub shading: GarmentShading,
}

/// One frame to draw. Absent parts are not drawn.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderFrame {
    pub body: Option<MeshData>,
    pub garment: Option<GarmentData>,
    /// The 25 Kinect joints (world space), for the skeleton overlay.
    pub skeleton: Option<[Vec3; crate::skeleton::JOINT_COUNT]>,
    /// The on-screen line (frame rate, latency, ...), top left.
    pub overlay: String,
    /// A line stamped at the bottom of every image, e.g. [`BERKELEY_ACKNOWLEDGMENT`].
    pub acknowledgment: Option<String>,
    /// When the pose behind this frame was captured (Unix ns), for the latency read-out.
    pub captured_unix_ns: Option<u64>,
}

/// Where frames to draw come from: the stand-in sequence ([`sequence::PreviewSource`]),
/// a replay of a sim's recording ([`replay::ReplayFrames`]), or the transport
/// ([`sink::MailboxSource`]).
pub trait FrameSource {
    /// The next frame, or `None` when the source is exhausted.
    fn next_frame(&mut self) -> Result<Option<RenderFrame>>;
    /// Starts again from the first frame (the window's reset key).
    fn rewind(&mut self) {}
}

/// The acknowledgment an image needs for a garment loaded from `path`: the Berkeley line
/// for files of the UC Berkeley Garment Library, nothing otherwise.
pub fn acknowledgment_for(path: &Path) -> Option<String> {
    let p = path.to_string_lossy().to_ascii_lowercase();
    (p.contains("berkeley")).then(|| BERKELEY_ACKNOWLEDGMENT.to_string())
}

/// An sRGB RGBA8 image, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

impl Image {
    pub fn filled(width: u32, height: u32, rgba: [u8; 4]) -> Image {
        Image {
            width,
            height,
            rgba: rgba.repeat((width * height) as usize),
        }
    }

    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = (y as usize * self.width as usize + x as usize) * 4;
        [
            self.rgba[i],
            self.rgba[i + 1],
            self.rgba[i + 2],
            self.rgba[i + 3],
        ]
    }

    /// Box-filtered downscale to `width` (height keeps the aspect ratio).
    pub fn downscale(&self, width: u32) -> Image {
        let width = width.clamp(1, self.width.max(1));
        let height = ((self.height as u64 * width as u64) / self.width.max(1) as u64).max(1) as u32;
        let mut out = Image::filled(width, height, [0, 0, 0, 255]);
        for y in 0..height {
            let y0 = y * self.height / height;
            let y1 = ((y + 1) * self.height / height).max(y0 + 1);
            for x in 0..width {
                let x0 = x * self.width / width;
                let x1 = ((x + 1) * self.width / width).max(x0 + 1);
                let mut acc = [0u32; 4];
                for sy in y0..y1 {
                    for sx in x0..x1 {
                        let p = self.pixel(sx, sy);
                        (0..4).for_each(|c| acc[c] += p[c] as u32);
                    }
                }
                let n = (y1 - y0) * (x1 - x0);
                let i = (y as usize * width as usize + x as usize) * 4;
                (0..4).for_each(|c| out.rgba[i + c] = (acc[c] / n) as u8);
            }
        }
        out
    }
}

/// sRGB byte → linear 0..1.
pub fn srgb_to_linear(v: u8) -> f32 {
    let c = v as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Draws one `frame` headless, `size` pixels square, and writes it to `path` (the stress
/// maps of `tryon fit` and the last frames of `bench stability`).
pub fn write_frame_png(frame: &RenderFrame, size: u32, path: &Path) -> Result<()> {
    let mut r = gpu::Renderer::new_headless(size, size)?;
    r.update(frame);
    let img = r
        .render()?
        .ok_or_else(|| RenderError::Readback("the renderer returned no image".into()))?;
    write_png(path, &img)
}

/// Writes an image as an 8-bit RGBA PNG.
pub fn write_png(path: &Path, img: &Image) -> Result<()> {
    let err = |reason: String| RenderError::Png {
        path: path.to_path_buf(),
        reason,
    };
    let file = std::fs::File::create(path).map_err(|e| err(e.to_string()))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), img.width, img.height);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    let mut w = enc.write_header().map_err(|e| err(e.to_string()))?;
    w.write_image_data(&img.rgba)
        .map_err(|e| err(e.to_string()))?;
    w.finish().map_err(|e| err(e.to_string()))
}

/// Reads an 8-bit RGB or RGBA PNG (e.g. a golden reference).
pub fn read_png(path: &Path) -> Result<Image> {
    let err = |reason: String| RenderError::Png {
        path: path.to_path_buf(),
        reason,
    };
    let file = std::fs::File::open(path).map_err(|e| err(e.to_string()))?;
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .map_err(|e| err(e.to_string()))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| err("image too large".into()))?;
    let mut buf = vec![0; size];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| err(e.to_string()))?;
    if info.bit_depth != png::BitDepth::Eight {
        return Err(err(format!("bit depth {:?}, expected 8", info.bit_depth)));
    }
    let px = (info.width * info.height) as usize;
    let rgba = match info.color_type {
        png::ColorType::Rgba => buf[..px * 4].to_vec(),
        png::ColorType::Rgb => buf[..px * 3]
            .chunks(3)
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect(),
        other => return Err(err(format!("colour type {other:?}, expected RGB(A)"))),
    };
    Ok(Image {
        width: info.width,
        height: info.height,
        rgba,
    })
}

/// Thumbnails of `images` in a grid (about square), each labelled with its index.
pub fn contact_sheet(images: &[Image]) -> Result<Image> {
    let labels: Vec<String> = (0..images.len()).map(|k| format!("#{k}")).collect();
    contact_sheet_labelled(images, &labels)
}

/// [`contact_sheet`] with a label of its own on each thumbnail (`labels[k]` on image k).
pub fn contact_sheet_labelled(images: &[Image], labels: &[String]) -> Result<Image> {
    const THUMB_W: u32 = 320;
    const GAP: u32 = 4;
    let first = images
        .first()
        .ok_or_else(|| RenderError::Blank("a contact sheet of no images".into()))?;
    let cols = (images.len() as f32).sqrt().ceil() as u32;
    let rows = (images.len() as u32).div_ceil(cols);
    let tw = THUMB_W.min(first.width);
    let th = ((first.height as u64 * tw as u64) / first.width as u64) as u32;
    let mut sheet = Image::filled(
        cols * (tw + GAP) + GAP,
        rows * (th + GAP) + GAP,
        [24, 24, 28, 255],
    );
    for (k, img) in images.iter().enumerate() {
        let t = img.downscale(tw);
        let (ox, oy) = (
            GAP + (k as u32 % cols) * (tw + GAP),
            GAP + (k as u32 / cols) * (th + GAP),
        );
        for y in 0..t.height.min(th) {
            let src = (y * t.width * 4) as usize;
            let dst = (((oy + y) * sheet.width + ox) * 4) as usize;
            sheet.rgba[dst..dst + (t.width * 4) as usize]
                .copy_from_slice(&t.rgba[src..src + (t.width * 4) as usize]);
        }
        let label = text::TextBitmap::new(&[labels.get(k).map_or("", |s| s.as_str())], 13.0);
        text::stamp(
            &mut sheet,
            &label,
            (ox + tw) as i32 - label.width as i32 - 4,
            (oy + th) as i32 - label.height as i32 - 3,
            [255, 255, 255],
        );
    }
    Ok(sheet)
}

/// What [`check_picture`] measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PictureStats {
    /// Distinct colours among sampled pixels.
    pub distinct_colours: usize,
    /// Share of pixels that differ from the most common (background) colour.
    pub foreground_share: f32,
}

/// Fails for a blank picture: too small, too few colours, or almost all background.
pub fn check_picture(img: &Image) -> Result<PictureStats> {
    if img.width < 16 || img.height < 16 || img.rgba.len() != (img.width * img.height * 4) as usize
    {
        return Err(RenderError::Blank(format!(
            "{}x{} with {} bytes",
            img.width,
            img.height,
            img.rgba.len()
        )));
    }
    let mut counts = std::collections::BTreeMap::<[u8; 3], usize>::new();
    let step = ((img.width * img.height) as usize / 20_000).max(1);
    let mut sampled = 0;
    for p in img.rgba.chunks(4).step_by(step) {
        *counts.entry([p[0], p[1], p[2]]).or_default() += 1;
        sampled += 1;
    }
    let background = counts.values().copied().max().unwrap_or(0);
    let stats = PictureStats {
        distinct_colours: counts.len(),
        foreground_share: 1.0 - background as f32 / sampled as f32,
    };
    if stats.distinct_colours < 50 || stats.foreground_share < 0.02 {
        return Err(RenderError::Blank(format!(
            "{} distinct colours, {:.1}% of pixels not background",
            stats.distinct_colours,
            stats.foreground_share * 100.0
        )));
    }
    Ok(stats)
}

/// How far apart two images are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageDiff {
    /// Mean absolute difference per RGB channel, in 0..255 steps.
    pub mean_abs: f32,
    /// Share of pixels where some channel differs by more than `threshold`.
    pub share_off: f32,
}

/// Compares two equally sized images channel by channel (alpha ignored).
pub fn compare(a: &Image, b: &Image, threshold: u8) -> Result<ImageDiff> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(RenderError::SizeMismatch(
            a.width, a.height, b.width, b.height,
        ));
    }
    let (mut sum, mut off) = (0u64, 0usize);
    for (p, q) in a.rgba.chunks(4).zip(b.rgba.chunks(4)) {
        let d: Vec<u8> = (0..3).map(|c| p[c].abs_diff(q[c])).collect();
        sum += d.iter().map(|&x| x as u64).sum::<u64>();
        off += d.iter().any(|&x| x > threshold) as usize;
    }
    let n = (a.width * a.height) as f32;
    Ok(ImageDiff {
        mean_abs: sum as f32 / (3.0 * n),
        share_off: off as f32 / n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_uniform_image_is_blank_and_a_noisy_one_is_not() {
        let flat = Image::filled(100, 100, [30, 30, 30, 255]);
        assert!(matches!(check_picture(&flat), Err(RenderError::Blank(_))));
        let mut noisy = flat.clone();
        for (i, p) in noisy
            .rgba
            .chunks_mut(4)
            .enumerate()
            .filter(|(i, _)| i % 3 == 0)
        {
            p[0] = (i * 7 % 251) as u8;
            p[1] = (i * 13 % 241) as u8;
        }
        check_picture(&noisy).unwrap();
    }

    #[test]
    fn a_png_round_trips_and_a_truncated_one_is_refused_with_its_path() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        let mut img = Image::filled(20, 10, [1, 2, 3, 255]);
        img.rgba[5] = 200;
        write_png(&p, &img).unwrap();
        assert_eq!(read_png(&p).unwrap(), img);
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        let e = read_png(&p).unwrap_err().to_string();
        assert!(e.contains("a.png"), "{e}");
    }

    #[test]
    fn a_contact_sheet_holds_every_frame() {
        let imgs: Vec<Image> = (0..5)
            .map(|k| Image::filled(64, 48, [k * 40, 0, 0, 255]))
            .collect();
        let s = contact_sheet(&imgs).unwrap();
        assert_eq!(s.width, 3 * 68 + 4);
        assert_eq!(s.height, 2 * 52 + 4);
        assert!(contact_sheet(&[]).is_err());
    }
}
