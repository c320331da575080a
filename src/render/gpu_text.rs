//! The renderer's text layer: blocks of text rasterised on the CPU ([`TextBitmap`]), packed
//! one under the other into a texture and drawn as pixel-aligned quads over the frame,
//! blended with premultiplied alpha. The same draw runs off-screen and in the window.
//!
//! Text is rasterised again only when a block or the frame size changes; the texture holds
//! just the text's boxes (not a whole frame), so a changing fps line uploads a strip of a
//! few kilobytes per frame.

use super::text::TextBitmap;

/// A block of lines drawn with its top-left corner at (x, y) pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct TextBlock {
    pub lines: Vec<String>,
    /// Font size in pixels (see [`super::text`]).
    pub px: f32,
    pub x: i32,
    pub y: i32,
    /// Linear RGB.
    pub color: [f32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct TextVertex {
    /// Normalised device coordinates.
    pos: [f32; 2],
    /// Texel of the atlas = pixel of the frame + delta.
    delta: [f32; 2],
    color: [f32; 3],
}

const ATLAS: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

// r: glyph coverage, g: shadow coverage; out: premultiplied glyph colour over black shadow.
const SHADER: &str = r#"
@group(0) @binding(0) var atlas: texture_2d<f32>;

struct VIn {
    @location(0) pos: vec2<f32>,
    @location(1) delta: vec2<f32>,
    @location(2) color: vec3<f32>,
};
struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) delta: vec2<f32>,
    @location(1) @interpolate(flat) color: vec3<f32>,
};

@vertex
fn vs(v: VIn) -> VOut {
    var o: VOut;
    o.clip = vec4<f32>(v.pos, 0.0, 1.0);
    o.delta = v.delta;
    o.color = v.color;
    return o;
}

@fragment
fn fs(i: VOut) -> @location(0) vec4<f32> {
    let c = textureLoad(atlas, vec2<i32>(floor(i.clip.xy) + i.delta), 0);
    let g = c.r;
    return vec4<f32>(i.color * g, g + c.g * (1.0 - g));
}
"#;

/// GPU state of the text layer (one per renderer).
pub struct TextLayer {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    texture: wgpu::Texture,
    bind_group: wgpu::BindGroup,
    vertices: wgpu::Buffer,
    count: u32,
    /// What the texture and vertices hold now: the blocks and the frame size.
    drawn: Option<(Vec<TextBlock>, u32, u32)>,
}

impl TextLayer {
    /// The layer for a target of `format` with `samples` samples and a `depth` attachment.
    pub fn new(
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
        samples: u32,
        depth: wgpu::TextureFormat,
    ) -> TextLayer {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("text shader"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("text atlas"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("text"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attrs = wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x2, 2 => Float32x3];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("text"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<TextVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attrs,
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            // The pass has a depth attachment; text ignores it.
            depth_stencil: Some(wgpu::DepthStencilState {
                format: depth,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Always),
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
                    blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let (texture, bind_group) = atlas(device, &layout, 256, 64);
        let vertices = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("text vertices"),
            size: 1 << 12,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        TextLayer {
            pipeline,
            layout,
            texture,
            bind_group,
            vertices,
            count: 0,
            drawn: None,
        }
    }

    /// Makes the layer draw `blocks` on a `width`×`height` frame (rasterises and uploads
    /// only when they changed).
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        blocks: &[TextBlock],
        (width, height): (u32, u32),
    ) {
        if self
            .drawn
            .as_ref()
            .is_some_and(|(b, w, h)| b == blocks && (*w, *h) == (width, height))
        {
            return;
        }
        self.drawn = Some((blocks.to_vec(), width, height));
        let bitmaps: Vec<(&TextBlock, TextBitmap)> = blocks
            .iter()
            .filter(|b| b.lines.iter().any(|l| !l.trim().is_empty()))
            .map(|b| {
                let lines: Vec<&str> = b.lines.iter().map(String::as_str).collect();
                (b, TextBitmap::new(&lines, b.px))
            })
            .collect();
        // Each box cut to the frame's width: text past the edge is not seen anyway.
        let aw = bitmaps
            .iter()
            .map(|(_, t)| t.width.min(width))
            .max()
            .unwrap_or(1);
        let ah: u32 = bitmaps.iter().map(|(_, t)| t.height).sum::<u32>().max(1);
        let size = self.texture.size();
        if aw > size.width || ah > size.height {
            let (w, h) = (
                aw.max(size.width).next_power_of_two(),
                ah.max(size.height).next_power_of_two(),
            );
            (self.texture, self.bind_group) = atlas(device, &self.layout, w, h);
        }
        let mut texels = vec![0u8; (aw * ah * 4) as usize];
        let mut verts = Vec::new();
        let ndc = |x: i32, y: i32| {
            [
                2.0 * x as f32 / width as f32 - 1.0,
                1.0 - 2.0 * y as f32 / height as f32,
            ]
        };
        let mut top = 0u32;
        for (b, t) in &bitmaps {
            let w = t.width.min(width);
            for y in 0..t.height {
                for x in 0..w {
                    let (s, d) = (
                        (y * t.width + x) as usize,
                        (((top + y) * aw + x) * 4) as usize,
                    );
                    texels[d] = t.glyph[s];
                    texels[d + 1] = t.shadow[s];
                }
            }
            let delta = [-b.x as f32, top as f32 - b.y as f32];
            let (x0, y0, x1, y1) = (b.x, b.y, b.x + w as i32, b.y + t.height as i32);
            for (x, y) in [(x0, y0), (x0, y1), (x1, y1), (x0, y0), (x1, y1), (x1, y0)] {
                verts.push(TextVertex {
                    pos: ndc(x, y),
                    delta,
                    color: b.color,
                });
            }
            top += t.height;
        }
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &self.texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            &texels,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(aw * 4),
                rows_per_image: Some(ah),
            },
            wgpu::Extent3d {
                width: aw,
                height: ah,
                depth_or_array_layers: 1,
            },
        );
        let bytes: &[u8] = bytemuck::cast_slice(&verts);
        if bytes.len() as u64 > self.vertices.size() {
            self.vertices = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("text vertices"),
                size: (bytes.len() as u64).next_power_of_two(),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
        }
        if !bytes.is_empty() {
            queue.write_buffer(&self.vertices, 0, bytes);
        }
        self.count = verts.len() as u32;
    }

    /// Draws the prepared text (after the scene: it goes on top).
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        if self.count == 0 {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.draw(0..self.count, 0..1);
    }
}

fn atlas(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    width: u32,
    height: u32,
) -> (wgpu::Texture, wgpu::BindGroup) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("text atlas"),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: ATLAS,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("text atlas"),
        layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::TextureView(&view),
        }],
    });
    (texture, bind_group)
}
