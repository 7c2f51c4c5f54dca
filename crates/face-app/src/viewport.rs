//! The shaded 3D view. An egui paint callback renders the mesh with wgpu
//! into its own colour + depth target in `prepare`, then draws that target
//! into egui's pass in `paint`: one path for the window and the headless
//! tests (whose render pass has no depth attachment).
//!
//! The head is drawn grey from the mesh's own vertices, or, given a
//! [`Skin`], with the texture made from the photos: then from the mesh split
//! at its UV seams (one GPU vertex per pair of a vertex and a UV, as
//! `face_core::io::export::glb_bytes_textured` writes a GLB), whose
//! positions and normals are gathered from the frame's vertices each time
//! the frame changes.
use std::borrow::Cow;
use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use egui_wgpu::wgpu;
use face_core::model::MeshUvs;
use glam::{Mat4, Vec3};
use image::RgbImage;
use wgpu::util::DeviceExt as _;

const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The skin texture's texels: sRGB, sampled (and filtered) in linear light.
const SKIN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// A vertex as the GPU takes it.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub struct Vertex {
    /// Position in the model frame.
    pub position: [f32; 3],
    /// Unit normal.
    pub normal: [f32; 3],
}

/// The mesh of one frame. The GPU copy is refreshed for each new `Frame`
/// (by identity: the rigid and the full stage's meshes come from one
/// document version).
pub struct Frame {
    /// The vertices.
    pub vertices: Vec<Vertex>,
}

/// The texture of the head for the 3D view, with the mesh split at its UV
/// seams: what a texture made by `face_core::texture::texture` needs on
/// the GPU, made off the UI thread ([`Skin::new`]).
pub struct Skin {
    /// The texture's side in texels (a power of two or not: each mip level
    /// halves it, rounding down, to 1).
    pub side: u32,
    /// The texture's mip levels, the full size first: RGBA8 sRGB texels,
    /// row-major, row 0 at the top.
    pub mips: Vec<Vec<u8>>,
    /// For each GPU vertex, the mesh vertex it takes its position and
    /// normal from.
    pub corners: Vec<u32>,
    /// For each GPU vertex, its place in the texture (0..1, u right, v
    /// down: row 0 at v = 0).
    pub uvs: Vec<[f32; 2]>,
    /// The mesh's triangles over the GPU vertices.
    pub triangles: Vec<[u32; 3]>,
}

impl Skin {
    /// The texture `image` (sRGB, row 0 at the top) laid out by `uvs` (per
    /// corner of each of the mesh's `triangles`, v up as in OBJ): its mip
    /// chain, and the mesh split where a vertex has more than one UV.
    pub fn new(image: &RgbImage, triangles: &[[u32; 3]], uvs: &MeshUvs) -> Skin {
        let mut index = std::collections::HashMap::new();
        let mut corners = Vec::new();
        let mut texcoords = Vec::new();
        let split = triangles
            .iter()
            .zip(&uvs.triangles)
            .map(|(t, uv)| {
                std::array::from_fn(|c| {
                    *index.entry((t[c], uv[c])).or_insert_with(|| {
                        let [u, v] = uvs
                            .texcoords
                            .get(uv[c] as usize)
                            .copied()
                            .unwrap_or_default();
                        corners.push(t[c]);
                        texcoords.push([u, 1.0 - v]);
                        corners.len() as u32 - 1
                    })
                })
            })
            .collect();
        Skin {
            side: image.width(),
            mips: mip_chain(image),
            corners,
            uvs: texcoords,
            triangles: split,
        }
    }
}

/// The mip levels of the square sRGB `image` as RGBA8, down to 1 x 1:
/// each the level above halved (a side rounded down) by the `image`
/// crate's triangle filter. That averages sRGB values, not linear light,
/// which darkens an edge between light and dark a little (a skin texture
/// has few); but its optimised code makes the chain in milliseconds, where
/// a linear-light loop in this crate took a third of a second in a debug
/// build. (Through `DynamicImage`'s own methods: the generic
/// `imageops::resize` would be compiled here, unoptimised, as slow.)
fn mip_chain(image: &RgbImage) -> Vec<Vec<u8>> {
    let mut level =
        image::DynamicImage::ImageRgba8(image::DynamicImage::from(image.clone()).into_rgba8());
    let mut mips = Vec::new();
    while level.width() > 1 {
        let half = level.width() / 2;
        let next = level.resize_exact(half, half, image::imageops::FilterType::Triangle);
        mips.push(std::mem::replace(&mut level, next).into_rgba8().into_raw());
    }
    mips.push(level.into_rgba8().into_raw());
    mips
}

/// The orbit camera of the 3D view (transient UI state).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    /// Turn about the vertical axis, radians (0: looking at the face).
    pub yaw: f32,
    /// Elevation, radians.
    pub pitch: f32,
    /// Distance as a multiple of the mesh's radius.
    pub distance: f32,
}

impl Default for Orbit {
    fn default() -> Self {
        Orbit {
            yaw: 0.0,
            pitch: 0.0,
            distance: 3.2,
        }
    }
}

impl Orbit {
    /// Where the camera is for a mesh around `centre` of `radius`.
    pub fn eye(&self, centre: Vec3, radius: f32) -> Vec3 {
        let dir = Vec3::new(
            self.yaw.sin() * self.pitch.cos(),
            self.pitch.sin(),
            self.yaw.cos() * self.pitch.cos(),
        );
        centre + dir * self.distance * radius
    }

    /// View-projection for a mesh around `centre` of `radius`, for an
    /// image of `aspect` (width / height).
    pub fn view_proj(&self, centre: Vec3, radius: f32, aspect: f32) -> Mat4 {
        let distance = self.distance * radius;
        let eye = self.eye(centre, radius);
        let view = glam::camera::rh::view::look_at_mat4(eye, centre, Vec3::Y);
        let proj = glam::camera::rh::proj::directx::perspective(
            30f32.to_radians(),
            aspect.max(1e-3),
            (distance - 2.0 * radius).max(distance * 0.05),
            distance + 2.0 * radius,
        );
        proj * view
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Uniforms {
    view_proj: [[f32; 4]; 4],
    light: [f32; 4],
}

/// The pipelines' shaders: `vs_mesh` / `fs_mesh` draw the lit mesh with
/// [`Uniforms`] and [`Vertex`], `vs_skin` / `fs_skin` the textured one (and
/// a UV per vertex, the [`Skin`] in group 1); `vs_blit` / `fs_blit` copy
/// the target into egui's pass.
const SHADER: &str = include_str!("viewport.wgsl");

/// The GPU side, kept in egui-wgpu's callback resources.
pub struct Renderer {
    mesh_pipeline: wgpu::RenderPipeline,
    skin_pipeline: wgpu::RenderPipeline,
    blit_pipeline: wgpu::RenderPipeline,
    /// A texture and its sampler (the target's for the blit, the skin's).
    texture_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    skin_sampler: wgpu::Sampler,
    uniforms: wgpu::Buffer,
    uniform_group: wgpu::BindGroup,
    indices: wgpu::Buffer,
    index_count: u32,
    /// The frame last copied to the GPU, and its copy.
    vertices: Option<(Arc<Frame>, wgpu::Buffer)>,
    /// The skin last uploaded, kept while the view is drawn grey.
    skin: Option<SkinGpu>,
    target: Option<Target>,
}

/// A [`Skin`] on the GPU.
struct SkinGpu {
    skin: Arc<Skin>,
    /// The texture and its sampler.
    group: wgpu::BindGroup,
    uvs: wgpu::Buffer,
    indices: wgpu::Buffer,
    /// The frame whose vertices were last gathered for the skin's corners,
    /// and their copy.
    vertices: Option<(Arc<Frame>, wgpu::Buffer)>,
}

struct Target {
    size: [u32; 2],
    colour: wgpu::TextureView,
    depth: wgpu::TextureView,
    blit_group: wgpu::BindGroup,
}

impl Renderer {
    /// Creates the pipelines for a mesh with `triangles`, drawing into
    /// egui's `target_format`, and stores them in the egui renderer.
    pub fn install(render_state: &egui_wgpu::RenderState, triangles: &[[u32; 3]]) {
        let renderer = Renderer::new(&render_state.device, render_state.target_format, triangles);
        render_state
            .renderer
            .write()
            .callback_resources
            .insert(renderer);
    }

    fn new(
        device: &wgpu::Device,
        target_format: wgpu::TextureFormat,
        triangles: &[[u32; 3]],
    ) -> Renderer {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("faceadapt 3D view"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let uniform_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("faceadapt uniforms"),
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
        let texture_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("faceadapt blit"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let layout = |group: &wgpu::BindGroupLayout| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: &[Some(group)],
                immediate_size: 0,
            })
        };
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
        };
        let uv_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<[f32; 2]>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![2 => Float32x2],
        };
        let skin_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: None,
            bind_group_layouts: &[Some(&uniform_layout), Some(&texture_layout)],
            immediate_size: 0,
        });
        let mesh_pipeline = lit_pipeline(
            device,
            &module,
            "mesh",
            &layout(&uniform_layout),
            &[Some(vertex_layout.clone())],
        );
        let skin_pipeline = lit_pipeline(
            device,
            &module,
            "skin",
            &skin_layout,
            &[Some(vertex_layout), Some(uv_layout)],
        );
        let blit_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("faceadapt blit"),
            layout: Some(&layout(&texture_layout)),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_blit"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_blit"),
                compilation_options: Default::default(),
                targets: &[Some(target_format.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("faceadapt uniforms"),
            size: std::mem::size_of::<Uniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let uniform_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &uniform_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            }],
        });
        let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("faceadapt indices"),
            contents: bytemuck::cast_slice(&flat),
            usage: wgpu::BufferUsages::INDEX,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let skin_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("faceadapt skin"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        Renderer {
            mesh_pipeline,
            skin_pipeline,
            blit_pipeline,
            texture_layout,
            sampler,
            skin_sampler,
            uniforms,
            uniform_group,
            indices,
            index_count: flat.len() as u32,
            vertices: None,
            skin: None,
            target: None,
        }
    }

    /// Uploads `skin` unless it is the one uploaded last.
    fn upload_skin(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, skin: &Arc<Skin>) {
        if self
            .skin
            .as_ref()
            .is_some_and(|s| Arc::ptr_eq(&s.skin, skin))
        {
            return;
        }
        let texture = device.create_texture_with_data(
            queue,
            &wgpu::TextureDescriptor {
                label: Some("faceadapt skin"),
                size: wgpu::Extent3d {
                    width: skin.side,
                    height: skin.side,
                    depth_or_array_layers: 1,
                },
                mip_level_count: skin.mips.len() as u32,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: SKIN_FORMAT,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            &skin.mips.concat(),
        );
        let view = texture.create_view(&Default::default());
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("faceadapt skin"),
            layout: &self.texture_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.skin_sampler),
                },
            ],
        });
        let buffer = |label, contents, usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        self.skin = Some(SkinGpu {
            skin: skin.clone(),
            group,
            uvs: buffer(
                "faceadapt skin uvs",
                bytemuck::cast_slice(&skin.uvs),
                wgpu::BufferUsages::VERTEX,
            ),
            indices: buffer(
                "faceadapt skin indices",
                bytemuck::cast_slice(&skin.triangles),
                wgpu::BufferUsages::INDEX,
            ),
            vertices: None,
        });
    }

    fn target(&mut self, device: &wgpu::Device, size: [u32; 2]) -> &Target {
        if self.target.as_ref().is_none_or(|t| t.size != size) {
            let texture = |format, usage| {
                device
                    .create_texture(&wgpu::TextureDescriptor {
                        label: Some("faceadapt 3D view"),
                        size: wgpu::Extent3d {
                            width: size[0],
                            height: size[1],
                            depth_or_array_layers: 1,
                        },
                        mip_level_count: 1,
                        sample_count: 1,
                        dimension: wgpu::TextureDimension::D2,
                        format,
                        usage,
                        view_formats: &[],
                    })
                    .create_view(&Default::default())
            };
            let colour = texture(
                COLOUR_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            );
            let depth = texture(DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
            let blit_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout: &self.texture_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&colour),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::Sampler(&self.sampler),
                    },
                ],
            });
            self.target = Some(Target {
                size,
                colour,
                depth,
                blit_group,
            });
        }
        let Some(t) = &self.target else {
            unreachable!("the target was just made")
        };
        t
    }
}

/// The pipeline that draws the lit head with `vs_<name>` / `fs_<name>`
/// into the 3D view's own target, from vertices in `buffers`.
fn lit_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    name: &str,
    layout: &wgpu::PipelineLayout,
    buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
) -> wgpu::RenderPipeline {
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(&format!("faceadapt {name}")),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(&format!("vs_{name}")),
            compilation_options: Default::default(),
            buffers,
        },
        // Both sides: the inside, seen through the mouth and the eyes, is
        // drawn dark by the fragment shader (the front is counter-clockwise).
        primitive: wgpu::PrimitiveState {
            front_face: wgpu::FrontFace::Ccw,
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(&format!("fs_{name}")),
            compilation_options: Default::default(),
            targets: &[Some(COLOUR_FORMAT.into())],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// One frame's draw of the 3D view.
pub struct Callback {
    /// The mesh.
    pub frame: Arc<Frame>,
    /// The texture to draw it with (None: grey).
    pub skin: Option<Arc<Skin>>,
    /// Model frame to clip space.
    pub view_proj: Mat4,
    /// Light direction (model frame, towards the light).
    pub light: Vec3,
    /// The target's size in physical pixels.
    pub size_px: [u32; 2],
}

/// Copies `vertices()` into `copy` unless it holds `frame`'s already (by
/// identity), reusing the buffer where the count is the same.
fn refresh_vertices<'a>(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    copy: &mut Option<(Arc<Frame>, wgpu::Buffer)>,
    frame: &Arc<Frame>,
    vertices: impl FnOnce() -> Cow<'a, [Vertex]>,
) {
    if copy.as_ref().is_some_and(|(f, _)| Arc::ptr_eq(f, frame)) {
        return;
    }
    let vertices = vertices();
    let bytes: &[u8] = bytemuck::cast_slice(&vertices);
    let buffer = match copy.take() {
        Some((_, buffer)) if buffer.size() == bytes.len() as u64 => {
            queue.write_buffer(&buffer, 0, bytes);
            buffer
        }
        _ => device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("faceadapt vertices"),
            contents: bytes,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        }),
    };
    *copy = Some((frame.clone(), buffer));
}

impl egui_wgpu::CallbackTrait for Callback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(r) = resources.get_mut::<Renderer>() else {
            return Vec::new();
        };
        let uniforms = Uniforms {
            view_proj: self.view_proj.to_cols_array_2d(),
            light: self.light.extend(0.0).to_array(),
        };
        queue.write_buffer(&r.uniforms, 0, bytemuck::bytes_of(&uniforms));
        let frame = &self.frame;
        if let Some(skin) = &self.skin {
            r.upload_skin(device, queue, skin);
        }
        match (&self.skin, &mut r.skin) {
            // Textured: the frame's vertices gathered for the skin's corners
            // (one past the frame's, of another head's skin, takes vertex 0
            // rather than stop the view).
            (Some(_), Some(gpu)) => {
                let corners = &gpu.skin.corners;
                refresh_vertices(device, queue, &mut gpu.vertices, frame, || {
                    let at = |v: u32| frame.vertices.get(v as usize).or(frame.vertices.first());
                    Cow::Owned(corners.iter().filter_map(|&v| at(v).copied()).collect())
                });
            }
            _ => refresh_vertices(device, queue, &mut r.vertices, frame, || {
                Cow::Borrowed(&frame.vertices)
            }),
        }
        let size = [self.size_px[0].max(1), self.size_px[1].max(1)];
        r.target(device, size);
        let Some(target) = &r.target else {
            return Vec::new();
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("faceadapt 3D view"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target.colour,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: 0.11,
                        g: 0.12,
                        b: 0.14,
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth,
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
        if frame.vertices.is_empty() {
            return Vec::new();
        }
        pass.set_bind_group(0, &r.uniform_group, &[]);
        match (&self.skin, &r.skin, &r.vertices) {
            (
                Some(_),
                Some(SkinGpu {
                    group,
                    uvs,
                    indices,
                    vertices: Some((_, vertices)),
                    skin,
                }),
                _,
            ) => {
                pass.set_pipeline(&r.skin_pipeline);
                pass.set_bind_group(1, group, &[]);
                pass.set_vertex_buffer(0, vertices.slice(..));
                pass.set_vertex_buffer(1, uvs.slice(..));
                pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..3 * skin.triangles.len() as u32, 0, 0..1);
            }
            (None, _, Some((_, vertices))) => {
                pass.set_pipeline(&r.mesh_pipeline);
                pass.set_vertex_buffer(0, vertices.slice(..));
                pass.set_index_buffer(r.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..r.index_count, 0, 0..1);
            }
            _ => {}
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(Renderer {
            blit_pipeline,
            target: Some(target),
            ..
        }) = resources.get::<Renderer>()
        else {
            return;
        };
        pass.set_pipeline(blit_pipeline);
        pass.set_bind_group(0, &target.blit_group, &[]);
        pass.draw(0..3, 0..1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two triangles over a square, sharing the edge 1-2, with a seam
    /// along it: vertex 2 has one UV in the first triangle and another in
    /// the second; vertex 1 keeps one.
    #[test]
    fn a_skin_splits_the_mesh_at_its_uv_seams_and_flips_v() {
        let triangles = [[0, 1, 2], [2, 1, 3]];
        let uvs = MeshUvs {
            texcoords: vec![[0.0, 0.0], [0.5, 0.0], [0.0, 1.0], [0.6, 1.0], [1.0, 1.0]],
            triangles: vec![[0, 1, 2], [3, 1, 4]],
        };
        let image = RgbImage::from_pixel(8, 8, image::Rgb([200, 150, 120]));
        let skin = Skin::new(&image, &triangles, &uvs);
        assert_eq!(skin.corners, [0, 1, 2, 2, 3]);
        assert_eq!(skin.triangles, [[0, 1, 2], [3, 1, 4]]);
        // Row 0 at the top: v = 1 (OBJ's top) is 0 here.
        assert_eq!(skin.uvs[2], [0.0, 0.0]);
        assert_eq!(skin.uvs[3], [0.6, 0.0]);
        assert_eq!(skin.uvs[0], [0.0, 1.0]);
        // 8, 4, 2, 1 texels a side, each level the same flat colour.
        let sides: Vec<usize> = skin.mips.iter().map(|m| m.len() / 4).collect();
        assert_eq!(sides, [64, 16, 4, 1]);
        for m in &skin.mips {
            assert_eq!(&m[..4], &[200, 150, 120, 255]);
        }
    }
}
