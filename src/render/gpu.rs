//! The wgpu renderer behind both the off-screen path and the window.

use super::camera::{Camera, View};
use super::gpu_text::{TextBlock, TextLayer};
use super::mesh::{self, Overlay, Vertex};
use super::{text, Image, RenderError, RenderFrame, Result};
use glam::Vec3;
use std::sync::Arc;

/// What is drawn, switchable at run time (the window's keys flip these).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Garment coloured by strain (else plain fabric).
    pub stress_map: bool,
    pub skeleton: bool,
    pub floor: bool,
    /// Lighting off draws every colour as is (used to check the stress-map colours).
    pub lighting: bool,
    /// The top-left text line.
    pub overlay: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            stress_map: true,
            skeleton: false,
            floor: true,
            lighting: true,
            overlay: true,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    params: [f32; 4],
}

enum Target {
    Offscreen {
        color: wgpu::Texture,
        /// Kept between frames: allocating it per frame costs as much as a small draw.
        readback: wgpu::Buffer,
    },
    Surface {
        surface: wgpu::Surface<'static>,
        config: wgpu::SurfaceConfiguration,
    },
}

const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const OFFSCREEN: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const MAX_SIDE: u32 = 8192;

/// Font size of the on-screen text for a frame `height` pixels high: 11 px (capitals about
/// 7 px high) up to 360 px, growing with the height beyond.
pub fn text_px(height: u32) -> f32 {
    11.0 * (height as f32 / 360.0).max(1.0)
}

/// One renderer for the window and for off-screen frames: `new_*` (init), [`resize`],
/// [`update`] (the frame to draw), [`render`].
///
/// [`resize`]: Renderer::resize
/// [`update`]: Renderer::update
/// [`render`]: Renderer::render
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter: wgpu::AdapterInfo,
    target: Target,
    format: wgpu::TextureFormat,
    width: u32,
    height: u32,
    samples: u32,
    msaa: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
    scene_pipeline: wgpu::RenderPipeline,
    overlay_pipeline: wgpu::RenderPipeline,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    vertices: wgpu::Buffer,
    text: TextLayer,
    frame: RenderFrame,
    /// Camera placement; the framing target is smoothed in the window.
    pub camera: Camera,
    pub options: RenderOptions,
    /// Exponential smoothing of the framing per rendered frame (0 = snap each frame).
    pub framing_smoothing: f32,
    /// Keep the framing of earlier frames and only widen it (sequences: a steady camera).
    pub hold_framing: bool,
    framed: Option<(Vec3, f32)>,
    last_view: Option<View>,
    skipped_triangles: usize,
}

fn check_size(width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(RenderError::BadSize { width, height });
    }
    Ok(())
}

/// The adapter a renderer would use, without opening a device (for skip messages).
pub fn probe_adapter() -> Result<wgpu::AdapterInfo> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        ..Default::default()
    }))
    .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
    Ok(adapter.get_info())
}

impl Renderer {
    /// An off-screen renderer of `width`×`height` sRGB frames.
    pub fn new_headless(width: u32, height: u32) -> Result<Renderer> {
        Self::new_headless_with_samples(width, height, 4)
    }

    /// Off-screen with at most `max_samples` samples per pixel (1 = no multisampling).
    pub fn new_headless_with_samples(
        width: u32,
        height: u32,
        max_samples: u32,
    ) -> Result<Renderer> {
        check_size(width, height)?;
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let (device, queue) = open_device(&adapter)?;
        let color = device.create_texture(&color_desc(width, height));
        let readback = readback_buffer(&device, width, height);
        Self::build(
            device,
            queue,
            &adapter,
            Target::Offscreen { color, readback },
            OFFSCREEN,
            (width, height),
            max_samples,
        )
    }

    /// A renderer that presents into `window` (a winit window or anything with handles).
    pub fn new_window(
        window: Arc<winit::window::Window>,
        width: u32,
        height: u32,
    ) -> Result<Renderer> {
        let (width, height) = (width.clamp(1, MAX_SIDE), height.clamp(1, MAX_SIDE));
        let instance = wgpu::Instance::new(
            wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(window.clone())),
        );
        let surface = instance
            .create_surface(window)
            .map_err(|e| RenderError::Surface(e.to_string()))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: Some(&surface),
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let (device, queue) = open_device(&adapter)?;
        let caps = surface.get_capabilities(&adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| RenderError::Surface("the surface offers no format".into()))?;
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            color_space: wgpu::SurfaceColorSpace::Auto,
            width,
            height,
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes[0],
            view_formats: vec![],
        };
        surface.configure(&device, &config);
        Self::build(
            device,
            queue,
            &adapter,
            Target::Surface { surface, config },
            format,
            (width, height),
            4,
        )
    }

    fn build(
        device: wgpu::Device,
        queue: wgpu::Queue,
        adapter: &wgpu::Adapter,
        target: Target,
        format: wgpu::TextureFormat,
        (width, height): (u32, u32),
        max_samples: u32,
    ) -> Result<Renderer> {
        let flags = adapter.get_texture_format_features(format).flags;
        let samples = if max_samples >= 4 && flags.sample_count_supported(4) {
            4
        } else {
            1
        };
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("tryon shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &bgl,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("tryon"),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let attrs =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Float32];
        let pipeline = |depth_test: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(if depth_test { "scene" } else { "overlay" }),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some("vs"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Vertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &attrs,
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH,
                    depth_write_enabled: Some(depth_test),
                    depth_compare: Some(if depth_test {
                        wgpu::CompareFunction::Less
                    } else {
                        wgpu::CompareFunction::Always
                    }),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: samples,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some("fs"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let scene_pipeline = pipeline(true);
        let overlay_pipeline = pipeline(false);
        let vertices = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("vertices"),
            size: 1 << 16,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let (msaa, depth) = attachments(&device, format, samples, width, height);
        let text = TextLayer::new(&device, format, samples, DEPTH);
        Ok(Renderer {
            adapter: adapter.get_info(),
            device,
            queue,
            target,
            format,
            width,
            height,
            samples,
            msaa,
            depth,
            scene_pipeline,
            overlay_pipeline,
            globals,
            bind_group,
            vertices,
            text,
            frame: RenderFrame::default(),
            camera: Camera::default(),
            options: RenderOptions::default(),
            framing_smoothing: 0.0,
            hold_framing: false,
            framed: None,
            last_view: None,
            skipped_triangles: 0,
        })
    }

    /// Name and backend of the adapter in use, e.g. "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan)".
    pub fn adapter_name(&self) -> String {
        format!("{} ({:?})", self.adapter.name, self.adapter.backend)
    }

    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Samples per pixel (4 where the adapter supports multisampling).
    pub fn samples(&self) -> u32 {
        self.samples
    }

    /// Triangles left out so far because a corner was not finite.
    pub fn skipped_triangles(&self) -> usize {
        self.skipped_triangles
    }

    /// New size of the target (window resize, or another frame size off-screen).
    pub fn resize(&mut self, width: u32, height: u32) -> Result<()> {
        check_size(width, height)?;
        if (width, height) == (self.width, self.height) {
            return Ok(());
        }
        match &mut self.target {
            Target::Offscreen { color, readback } => {
                *color = self.device.create_texture(&color_desc(width, height));
                *readback = readback_buffer(&self.device, width, height);
            }
            Target::Surface { surface, config } => {
                config.width = width;
                config.height = height;
                surface.configure(&self.device, config);
            }
        }
        (self.width, self.height) = (width, height);
        (self.msaa, self.depth) =
            attachments(&self.device, self.format, self.samples, width, height);
        Ok(())
    }

    /// The frame to draw next.
    pub fn update(&mut self, frame: &RenderFrame) {
        self.frame.clone_from(frame);
    }

    /// Snaps the camera back to its default orbit and re-frames the content.
    pub fn reset_camera(&mut self) {
        self.camera = Camera::default();
        self.framed = None;
    }

    fn view(&mut self) -> View {
        let aspect = self.width as f32 / self.height as f32;
        let target = mesh::frame_bounds(&self.frame).map(|b| (b.center(), b.radius()));
        let (c, r) = match (self.framed, target) {
            (Some((c0, r0)), Some((c, r))) if self.hold_framing => {
                // The smallest sphere holding both: the view only ever widens.
                let d = c.distance(c0);
                if r0 >= d + r {
                    (c0, r0)
                } else if r >= d + r0 {
                    (c, r)
                } else {
                    let big = 0.5 * (d + r0 + r);
                    (c0 + (c - c0) / d * (big - r0), big)
                }
            }
            (Some((c0, r0)), Some((c, r))) if self.framing_smoothing > 0.0 => {
                let k = 1.0 - self.framing_smoothing.clamp(0.0, 0.999);
                (c0.lerp(c, k), r0 + (r - r0) * k)
            }
            (_, Some(t)) => t,
            (Some(f), None) => f,
            (None, None) => (Vec3::new(0.0, 1.0, 0.0), 1.0),
        };
        self.framed = Some((c, r));
        let v = self.camera.frame(c, r, aspect);
        self.last_view = Some(v);
        v
    }

    /// World → clip matrix of the last rendered frame (to find where a point was drawn).
    pub fn last_view_proj(&self) -> Option<glam::Mat4> {
        self.last_view.map(|v| v.view_proj)
    }

    /// Draws the current frame. Off-screen: returns the image. Window: presents it and
    /// returns `None` (also when the surface is not ready, e.g. minimised).
    pub fn render(&mut self) -> Result<Option<Image>> {
        let view = self.view();
        let o = self.options;
        let (mut verts, stats) =
            mesh::scene_vertices(&self.frame, o.stress_map, o.lighting, o.floor)?;
        self.skipped_triangles += stats.skipped_triangles;
        let scene_count = verts.len() as u32;
        let mut overlay = Overlay::new(self.width, self.height);
        if o.skeleton {
            if let Some(j) = &self.frame.skeleton {
                overlay.skeleton(j, view.view_proj);
            }
        }
        let blocks = self.text_blocks();
        self.text.prepare(
            &self.device,
            &self.queue,
            &blocks,
            (self.width, self.height),
        );
        let overlay_count = overlay.vertices.len() as u32;
        verts.extend(overlay.vertices);
        self.upload(&verts, view);

        let surface_tex = match &self.target {
            Target::Offscreen { .. } => None,
            Target::Surface { surface, config } => match surface.get_current_texture() {
                wgpu::CurrentSurfaceTexture::Success(t)
                | wgpu::CurrentSurfaceTexture::Suboptimal(t) => Some(t),
                wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                    surface.configure(&self.device, config);
                    return Ok(None);
                }
                wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                    return Ok(None)
                }
                wgpu::CurrentSurfaceTexture::Validation => {
                    return Err(RenderError::Surface(
                        "validation error acquiring the frame".into(),
                    ))
                }
            },
        };
        let out_view = match (&self.target, &surface_tex) {
            (Target::Offscreen { color, .. }, _) => color.create_view(&Default::default()),
            (_, Some(t)) => t.texture.create_view(&Default::default()),
            _ => unreachable!("a surface target always has a texture here"),
        };
        let mut enc = self.device.create_command_encoder(&Default::default());
        {
            let bg = mesh::BACKGROUND;
            let (view, resolve) = match &self.msaa {
                Some(m) => (m, Some(&out_view)),
                None => (&out_view, None),
            };
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("frame"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: resolve,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: bg[0] as f64,
                            g: bg[1] as f64,
                            b: bg[2] as f64,
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.set_vertex_buffer(0, self.vertices.slice(..));
            if scene_count > 0 {
                pass.set_pipeline(&self.scene_pipeline);
                pass.draw(0..scene_count, 0..1);
            }
            if overlay_count > 0 {
                pass.set_pipeline(&self.overlay_pipeline);
                pass.draw(scene_count..scene_count + overlay_count, 0..1);
            }
            self.text.draw(&mut pass);
        }
        match (&self.target, surface_tex) {
            (Target::Offscreen { color, readback }, _) => {
                let img = self.read_back(enc, color, readback)?;
                Ok(Some(img))
            }
            (_, Some(t)) => {
                self.queue.submit([enc.finish()]);
                self.queue.present(t);
                Ok(None)
            }
            _ => Ok(None),
        }
    }

    /// The on-screen line (top left) and the acknowledgment (bottom, wrapped to the width
    /// so the whole line is on every image), sized to the frame's height.
    fn text_blocks(&self) -> Vec<TextBlock> {
        let px = text_px(self.height);
        let margin = (px * 0.5).round() as i32;
        let mut blocks = Vec::new();
        if self.options.overlay && !self.frame.overlay.is_empty() {
            blocks.push(TextBlock {
                lines: vec![self.frame.overlay.clone()],
                px,
                x: margin,
                y: margin,
                color: [0.95, 0.95, 0.9],
            });
        }
        if let Some(ack) = &self.frame.acknowledgment {
            let lines = text::wrap(ack, (self.width as i32 - 2 * margin).max(1) as f32, px);
            let h = (text::line_height(px) * lines.len() as u32 + text::shadow_offset(px)) as i32;
            blocks.push(TextBlock {
                lines,
                px,
                x: margin,
                y: self.height as i32 - h - margin / 2,
                color: [0.85, 0.85, 0.85],
            });
        }
        blocks
    }

    fn upload(&mut self, verts: &[Vertex], view: View) {
        let bytes: &[u8] = bytemuck::cast_slice(verts);
        if bytes.len() as u64 > self.vertices.size() {
            self.vertices = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("vertices"),
                size: (bytes.len() as u64).next_power_of_two(),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
        }
        if !bytes.is_empty() {
            self.queue.write_buffer(&self.vertices, 0, bytes);
        }
        let g = Globals {
            view_proj: view.view_proj.to_cols_array_2d(),
            eye: view.eye.extend(1.0).to_array(),
            params: [if self.options.lighting { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0],
        };
        self.queue
            .write_buffer(&self.globals, 0, bytemuck::bytes_of(&g));
    }

    fn read_back(
        &self,
        mut enc: wgpu::CommandEncoder,
        color: &wgpu::Texture,
        buf: &wgpu::Buffer,
    ) -> Result<Image> {
        let (w, h) = (self.width, self.height);
        let row = padded_row(w);
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: color,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: buf,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([enc.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        buf.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| RenderError::Readback(e.to_string()))?
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        let mut rgba = Vec::with_capacity((w * h * 4) as usize);
        {
            let data = buf
                .get_mapped_range(..)
                .map_err(|e| RenderError::Readback(e.to_string()))?;
            for y in 0..h as usize {
                let s = y * row as usize;
                rgba.extend_from_slice(&data[s..s + (w * 4) as usize]);
            }
        }
        buf.unmap();
        Ok(Image {
            width: w,
            height: h,
            rgba,
        })
    }
}

fn open_device(adapter: &wgpu::Adapter) -> Result<(wgpu::Device, wgpu::Queue)> {
    pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("tryon"),
        required_features: wgpu::Features::empty(),
        required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
        ..Default::default()
    }))
    .map_err(|e| RenderError::Device {
        adapter: adapter.get_info().name,
        reason: e.to_string(),
    })
}

/// Bytes per row of the read-back copy (rows are padded to wgpu's copy alignment).
fn padded_row(width: u32) -> u32 {
    (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
}

fn readback_buffer(device: &wgpu::Device, width: u32, height: u32) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: padded_row(width) as u64 * height as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    })
}

fn color_desc(width: u32, height: u32) -> wgpu::TextureDescriptor<'static> {
    wgpu::TextureDescriptor {
        label: Some("frame"),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: OFFSCREEN,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    }
}

fn attachments(
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
    samples: u32,
    width: u32,
    height: u32,
) -> (Option<wgpu::TextureView>, wgpu::TextureView) {
    let tex = |format, label| {
        device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&Default::default())
    };
    let msaa = (samples > 1).then(|| tex(format, "msaa"));
    (msaa, tex(DEPTH, "depth"))
}
