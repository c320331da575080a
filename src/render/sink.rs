//! The render stage of the pipeline: frames from the transport drawn on a thread of its
//! own ([`RenderSink`]), so the render loop keeps taking frames off the transport (and
//! stamping their arrival) while one is drawn, as a kiosk's vsync-driven loop would. The
//! avatar is skinned from the received joint transforms; which avatar comes with the
//! garment's topology ([`AvatarDescriptor`]), so render needs no body flags.

use super::{
    GarmentData, GarmentShading, Image, MeshData, RenderError, RenderFrame, Renderer, Result,
};
use crate::avatar::lbs::{JointPose, Skinner};
use crate::payload::{AvatarDescriptor, BodyPayload, FrameHeader};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// How the render stage draws.
#[derive(Debug, Clone)]
pub struct SinkOptions {
    /// Folder for `frame_NNNN.png` and `contact_sheet.png`.
    pub out: PathBuf,
    pub headless: bool,
    pub width: u32,
    pub height: u32,
    /// Write every n-th drawn frame as PNG (0 = none; the contact sheet is still written).
    pub png_every: u64,
    pub stress_map: bool,
    pub skeleton: bool,
    /// Stamped at the bottom of every frame (a garment license's acknowledgment).
    pub acknowledgment: Option<String>,
}

impl SinkOptions {
    pub fn new(out: &Path) -> Self {
        Self {
            out: out.to_path_buf(),
            headless: true,
            width: 1280,
            height: 720,
            png_every: 1,
            stress_map: true,
            skeleton: false,
            acknowledgment: None,
        }
    }
}

/// One received frame, owned (the transport's sample is released before drawing).
#[derive(Debug, Clone, Default)]
struct OwnedFrame {
    header: FrameHeader,
    body: Option<BodyPayload>,
    positions: Vec<glam::Vec3>,
    strain: Vec<[f32; 2]>,
    triangles: Arc<Vec<[u32; 3]>>,
    avatar: AvatarDescriptor,
}

/// The newest undrawn frame, handed from the render loop to a draw loop.
#[derive(Default)]
pub struct Mailbox {
    /// The newest frame not drawn yet (an older undrawn one is replaced: render shows the newest).
    slot: Mutex<(Option<OwnedFrame>, Vec<OwnedFrame>)>,
    cv: Condvar,
    done: AtomicBool,
    /// Set by the draw thread when it stopped (error or window closed).
    closed: AtomicBool,
}

/// What the draw thread did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SinkSummary {
    pub adapter: String,
    pub frames_received: u64,
    /// Frames replaced by a newer one before they could be drawn.
    pub frames_superseded: u64,
    pub frames_drawn: u64,
    pub pngs_written: u64,
    pub out: PathBuf,
    pub contact_sheet: Option<PathBuf>,
    /// Draw + read-back time per frame (the renderer's own frame time), ms.
    pub frame_ms: Option<crate::process::latency::Percentiles>,
    pub width: u32,
    pub height: u32,
}

/// The pipeline's [`crate::process::FrameSink`]: `show` copies the frame into a mailbox
/// and returns at once; a draw thread skins the avatar from the received joint transforms,
/// draws body + garment (stress map) with the one [`Renderer`], writes PNG frames and at
/// the end a contact sheet. So the render loop keeps taking frames off the transport (and
/// stamping their arrival) while a frame is being drawn, as a kiosk's vsync-driven draw
/// loop would.
pub struct RenderSink {
    mailbox: Arc<Mailbox>,
    thread: Option<std::thread::JoinHandle<Result<SinkSummary>>>,
    triangles: Arc<Vec<[u32; 3]>>,
    received: u64,
    superseded: u64,
}

impl RenderSink {
    /// Starts the draw thread (it opens the adapter and builds the avatar first).
    pub fn start(opts: SinkOptions) -> Result<Self> {
        std::fs::create_dir_all(&opts.out).map_err(|source| RenderError::Io {
            path: opts.out.clone(),
            op: "create",
            source,
        })?;
        let mailbox = Arc::new(Mailbox::default());
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<String>>();
        let mb = mailbox.clone();
        let thread = std::thread::Builder::new()
            .name("draw".into())
            .spawn(move || {
                // Below the latency-critical loops; the rasteriser's workers inherit it.
                crate::process::realtime::set_thread_nice(
                    crate::process::realtime::BACKGROUND_NICE,
                );
                crate::process::realtime::pin(crate::process::realtime::Cores::Others);
                let r = draw_loop(&opts, &mb, &ready_tx);
                mb.closed.store(true, Ordering::SeqCst);
                if let Err(e) = &r {
                    let _ = ready_tx.send(Err(RenderError::Thread(e.to_string())));
                }
                r
            })
            .map_err(|e| RenderError::Thread(e.to_string()))?;
        match ready_rx.recv() {
            Ok(Ok(adapter)) => eprintln!("render: adapter {adapter}"),
            other => {
                let e = match other {
                    Ok(Err(e)) => e,
                    _ => RenderError::Thread("it ended before it was ready".into()),
                };
                let _ = thread.join();
                return Err(e);
            }
        }
        Ok(Self {
            mailbox,
            thread: Some(thread),
            triangles: Arc::new(Vec::new()),
            received: 0,
            superseded: 0,
        })
    }

    /// A sink that only fills `mailbox` (the window's draw loop takes from it).
    pub fn mailbox_only(mailbox: Arc<Mailbox>) -> Self {
        Self {
            mailbox,
            thread: None,
            triangles: Arc::new(Vec::new()),
            received: 0,
            superseded: 0,
        }
    }

    /// Draws what is left, writes the contact sheet and returns what was done.
    pub fn finish(mut self) -> Result<SinkSummary> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<SinkSummary> {
        self.mailbox.done.store(true, Ordering::SeqCst);
        self.mailbox.cv.notify_all();
        let Some(t) = self.thread.take() else {
            return Err(RenderError::Thread(
                "the render sink was already finished".into(),
            ));
        };
        let mut s = t
            .join()
            .map_err(|_| RenderError::Thread("it panicked".into()))??;
        s.frames_received = self.received;
        s.frames_superseded = self.superseded;
        Ok(s)
    }
}

impl Drop for RenderSink {
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.finish_inner();
        }
    }
}

impl crate::process::FrameSink for RenderSink {
    fn show(
        &mut self,
        frame: &crate::process::RenderFrame<'_>,
    ) -> std::result::Result<bool, crate::process::StageError> {
        if self.mailbox.closed.load(Ordering::SeqCst) {
            return Ok(false);
        }
        if self.triangles.as_slice() != frame.triangles {
            self.triangles = Arc::new(frame.triangles.to_vec());
        }
        self.received += 1;
        let mut g = self.mailbox.slot.lock().unwrap_or_else(|p| p.into_inner());
        let mut f = g.1.pop().unwrap_or_default();
        f.header = *frame.header;
        f.body = frame.body.copied();
        f.positions.clear();
        f.positions.extend(
            frame
                .garment
                .positions
                .iter()
                .map(|p| glam::Vec3::from_array(*p)),
        );
        f.strain.clear();
        f.strain.extend_from_slice(frame.garment.strain);
        f.triangles = self.triangles.clone();
        f.avatar = *frame.avatar;
        if let Some(old) = g.0.replace(f) {
            self.superseded += 1;
            g.1.push(old);
        }
        drop(g);
        self.mailbox.cv.notify_one();
        Ok(true)
    }
}

/// The draw thread: newest frame → skin → draw → PNG; contact sheet at the end.
fn draw_loop(
    opts: &SinkOptions,
    mb: &Mailbox,
    ready: &std::sync::mpsc::Sender<Result<String>>,
) -> Result<SinkSummary> {
    let mut r = Renderer::new_headless(opts.width, opts.height)?;
    r.options.stress_map = opts.stress_map;
    r.options.skeleton = opts.skeleton;
    let mut skinner = AvatarSkinner::default();
    let _ = ready.send(Ok(r.adapter_name()));
    let mut thumbs = SheetThumbs::default();
    let mut times = Vec::new();
    let mut summary = SinkSummary {
        adapter: r.adapter_name(),
        out: opts.out.clone(),
        width: opts.width,
        height: opts.height,
        ..SinkSummary::default()
    };
    let mut last_draw: Option<Instant> = None;
    loop {
        let f = {
            let mut g = mb.slot.lock().unwrap_or_else(|p| p.into_inner());
            loop {
                if let Some(f) = g.0.take() {
                    break Some(f);
                }
                if mb.done.load(Ordering::SeqCst) {
                    break None;
                }
                g = mb
                    .cv
                    .wait_timeout(g, Duration::from_millis(50))
                    .unwrap_or_else(|p| p.into_inner())
                    .0;
            }
        };
        let Some(f) = f else { break };
        let t0 = Instant::now();
        let fps = last_draw.map(|l| 1.0 / l.elapsed().as_secs_f64().max(1e-6));
        last_draw = Some(Instant::now());
        let mut frame = build_frame(&f, &mut skinner, fps)?;
        frame.acknowledgment.clone_from(&opts.acknowledgment);
        r.update(&frame);
        let img = r
            .render()?
            .ok_or_else(|| RenderError::Readback("off-screen render returned no image".into()))?;
        times.push(t0.elapsed().as_nanos() as u64);
        let k = summary.frames_drawn;
        if opts.png_every > 0 && k.is_multiple_of(opts.png_every) {
            let path = opts.out.join(format!("frame_{k:04}.png"));
            super::write_png(&path, &img)?;
            summary.pngs_written += 1;
        }
        thumbs.offer(k, || img.downscale(320));
        summary.frames_drawn += 1;
        if summary.frames_drawn.is_multiple_of(30) {
            eprintln!("render: {} frames drawn", summary.frames_drawn);
        }
        let mut g = mb.slot.lock().unwrap_or_else(|p| p.into_inner());
        if g.1.len() < 4 {
            g.1.push(f);
        }
    }
    if !thumbs.kept.is_empty() {
        // At most 16 frames, evenly spread over the run.
        let n = thumbs.kept.len();
        let pick: Vec<Image> = (0..n.min(16))
            .map(|i| thumbs.kept[i * n / n.min(16)].1.clone())
            .collect();
        let sheet = super::contact_sheet(&pick)?;
        let path = opts.out.join("contact_sheet.png");
        super::write_png(&path, &sheet)?;
        summary.contact_sheet = Some(path);
    }
    summary.frame_ms = Some(crate::process::latency::percentiles(&times));
    Ok(summary)
}

/// Thumbnails for the contact sheet, spread evenly over a run of unknown length in bounded
/// memory: every `stride`-th frame is kept, and when [`SheetThumbs::HELD`] are held every
/// other one goes and the stride doubles. (Keeping every frame's thumbnail grew the
/// renderer by 230 KB a frame: 41 MB over a 60 s load run, gigabytes over a long demo.)
struct SheetThumbs {
    stride: u64,
    kept: Vec<(u64, Image)>,
}

impl Default for SheetThumbs {
    fn default() -> Self {
        SheetThumbs {
            stride: 1,
            kept: Vec::new(),
        }
    }
}

impl SheetThumbs {
    const HELD: usize = 32;

    /// Frame `k` (drawn in order from 0); `thumb` makes its thumbnail if it is kept.
    fn offer(&mut self, k: u64, thumb: impl FnOnce() -> Image) {
        if !k.is_multiple_of(self.stride) {
            return;
        }
        self.kept.push((k, thumb()));
        if self.kept.len() == Self::HELD {
            self.stride *= 2;
            let stride = self.stride;
            self.kept.retain(|(k, _)| k.is_multiple_of(stride));
        }
    }
}

/// The avatar a descriptor names, built once and rebuilt only when the descriptor changes.
#[derive(Default)]
pub struct AvatarSkinner {
    built: Option<(AvatarDescriptor, Skinner)>,
}

impl AvatarSkinner {
    /// The skinner of `d`'s avatar (built on first use).
    pub fn for_avatar(&mut self, d: &AvatarDescriptor) -> Result<&mut Skinner> {
        if self.built.as_ref().is_none_or(|(b, _)| b != d) {
            let avatar = crate::avatar::body::build_parametric(
                &d.measurements(),
                d.rest_pose(),
                d.body_vertices as usize,
            )?;
            self.built = Some((*d, Skinner::new(&avatar)?));
        }
        Ok(&mut self.built.as_mut().expect("built above").1)
    }
}

/// A received frame as the renderer draws it: the avatar skinned from the joint
/// transforms, the garment with its strain, the on-screen line.
fn build_frame(
    f: &OwnedFrame,
    skinners: &mut AvatarSkinner,
    fps: Option<f64>,
) -> Result<RenderFrame> {
    let body = match f.body {
        None => None,
        Some(b) => {
            let skinner = skinners.for_avatar(&f.avatar)?;
            skinner.skin_kinect(&JointPose::from_body(&b));
            Some(MeshData {
                positions: skinner.positions.clone(),
                normals: skinner.normals.clone(),
                triangles: skinner.triangles().to_vec(),
            })
        }
    };
    let fps = fps
        .map(|v| format!("{v:.1} fps"))
        .unwrap_or_else(|| "- fps".into());
    let s = &f.header.stamps;
    let latency = if s.render_received_ns >= s.capture_published_ns && s.capture_published_ns > 0 {
        format!(
            "{:.1} ms",
            (s.render_received_ns - s.capture_published_ns) as f64 / 1e6
        )
    } else {
        "-".into()
    };
    Ok(RenderFrame {
        body,
        garment: Some(GarmentData {
            positions: f.positions.clone(),
            triangles: f.triangles.as_ref().clone(),
            shading: GarmentShading::Strain {
                eta: f.strain.clone(),
                limit: f.avatar.strain_limit[1],
            },
        }),
        skeleton: f.body.map(|b| std::array::from_fn(|j| b.position(j))),
        overlay: format!("Frame {}  {fps}  latency {latency}", f.header.sequence),
        acknowledgment: None,
        captured_unix_ns: None,
    })
}

/// The window's frame source when frames come from the transport thread.
pub struct MailboxSource {
    pub mailbox: Arc<Mailbox>,
    skinners: AvatarSkinner,
    acknowledgment: Option<String>,
}

impl MailboxSource {
    pub fn new(mailbox: Arc<Mailbox>) -> Self {
        MailboxSource {
            mailbox,
            skinners: AvatarSkinner::default(),
            acknowledgment: None,
        }
    }

    /// Every frame stamped with `line` (a garment license's acknowledgment).
    pub fn with_acknowledgment(mut self, line: Option<String>) -> Self {
        self.acknowledgment = line;
        self
    }
}

impl super::FrameSource for MailboxSource {
    fn next_frame(&mut self) -> Result<Option<RenderFrame>> {
        let f = {
            let mut g = self.mailbox.slot.lock().unwrap_or_else(|p| p.into_inner());
            g.0.take()
        };
        let ack = &self.acknowledgment;
        f.map(|f| {
            build_frame(&f, &mut self.skinners, None).map(|mut r| {
                r.acknowledgment.clone_from(ack);
                r
            })
        })
        .transpose()
    }
}

impl Mailbox {
    /// Tells the draw side that no more frames will come.
    pub fn close(&self) {
        self.done.store(true, Ordering::SeqCst);
        self.cv.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_contact_sheet_keeps_at_most_32_thumbnails_spread_evenly_over_any_run() {
        for n in [1u64, 10, 31, 32, 33, 1000, 18_000] {
            let mut t = SheetThumbs::default();
            let mut made = 0;
            for k in 0..n {
                t.offer(k, || {
                    made += 1;
                    Image::filled(2, 2, [0; 4])
                });
            }
            let ks: Vec<u64> = t.kept.iter().map(|(k, _)| *k).collect();
            assert!(
                ks.len() < SheetThumbs::HELD && !ks.is_empty(),
                "{n}: {ks:?}"
            );
            assert_eq!(ks[0], 0);
            // Evenly spread: one stride apart, reaching the last stride of the run.
            assert!(
                ks.windows(2).all(|w| w[1] - w[0] == t.stride),
                "{n}: {ks:?}"
            );
            assert!(n - 1 - ks[ks.len() - 1] < t.stride, "{n}: {ks:?}");
            // Thumbnails are made only for frames that are kept at the time.
            assert!(
                made <= 2 * SheetThumbs::HELD as u64 + n.ilog2() as u64 * 16,
                "{n}: {made}"
            );
        }
    }
}
