//! The shaded 3D view. An egui paint callback renders the mesh with wgpu
//! into its own colour + depth target in `prepare`, then draws that target
//! into egui's pass in `paint`: one path for the window and the headless
//! tests (whose render pass has no depth attachment).
use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use egui_wgpu::wgpu;
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt as _;

const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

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

/// Both pipelines' shaders: `vs_mesh` / `fs_mesh` draw the lit mesh with
/// [`Uniforms`] and [`Vertex`]; `vs_blit` / `fs_blit` copy the target into
/// egui's pass.
const SHADER: &str = include_str!("viewport.wgsl");

/// The GPU side, kept in egui-wgpu's callback resources.
pub struct Renderer {
    mesh_pipeline: wgpu::RenderPipeline,
    blit_pipeline: wgpu::RenderPipeline,
    blit_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    uniforms: wgpu::Buffer,
    uniform_group: wgpu::BindGroup,
    indices: wgpu::Buffer,
    index_count: u32,
    /// The frame last copied to the GPU, and its copy.
    vertices: Option<(Arc<Frame>, wgpu::Buffer)>,
    target: Option<Target>,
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
        let blit_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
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
        let mesh_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("faceadapt mesh"),
            layout: Some(&layout(&uniform_layout)),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_mesh"),
                compilation_options: Default::default(),
                buffers: &[Some(vertex_layout)],
            },
            // Both sides: the inside, seen through the mouth and the eyes, is
            // drawn dark by `fs_mesh` (the front is counter-clockwise).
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
                module: &module,
                entry_point: Some("fs_mesh"),
                compilation_options: Default::default(),
                targets: &[Some(COLOUR_FORMAT.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        let blit_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("faceadapt blit"),
            layout: Some(&layout(&blit_layout)),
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
        Renderer {
            mesh_pipeline,
            blit_pipeline,
            blit_layout,
            sampler,
            uniforms,
            uniform_group,
            indices,
            index_count: flat.len() as u32,
            vertices: None,
            target: None,
        }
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
                layout: &self.blit_layout,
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

/// One frame's draw of the 3D view.
pub struct Callback {
    /// The mesh.
    pub frame: Arc<Frame>,
    /// Model frame to clip space.
    pub view_proj: Mat4,
    /// Light direction (model frame, towards the light).
    pub light: Vec3,
    /// The target's size in physical pixels.
    pub size_px: [u32; 2],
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
        let n = self.frame.vertices.len();
        let fresh = r
            .vertices
            .as_ref()
            .is_some_and(|(f, _)| Arc::ptr_eq(f, &self.frame));
        if !fresh {
            let bytes: &[u8] = bytemuck::cast_slice(&self.frame.vertices);
            let buffer = match r.vertices.take() {
                Some((old, buffer)) if old.vertices.len() == n => {
                    queue.write_buffer(&buffer, 0, bytes);
                    buffer
                }
                _ => device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("faceadapt vertices"),
                    contents: bytes,
                    usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                }),
            };
            r.vertices = Some((self.frame.clone(), buffer));
        }
        let size = [self.size_px[0].max(1), self.size_px[1].max(1)];
        r.target(device, size);
        let (Some(target), Some((_, vertices))) = (&r.target, &r.vertices) else {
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
        if n > 0 {
            pass.set_pipeline(&r.mesh_pipeline);
            pass.set_bind_group(0, &r.uniform_group, &[]);
            pass.set_vertex_buffer(0, vertices.slice(..));
            pass.set_index_buffer(r.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..r.index_count, 0, 0..1);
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
