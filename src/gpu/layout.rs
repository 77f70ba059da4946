//! Small constructors for bind group layout entries and bind group entries, shared by the
//! technique renderers.

/// A layout entry (never an array).
pub fn layout_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    ty: wgpu::BindingType,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty,
        count: None,
    }
}

/// A uniform buffer, with a dynamic offset when `dynamic`.
pub fn uniform_buffer(dynamic: bool) -> wgpu::BindingType {
    wgpu::BindingType::Buffer {
        ty: wgpu::BufferBindingType::Uniform,
        has_dynamic_offset: dynamic,
        min_binding_size: None,
    }
}

/// A storage buffer.
pub fn storage_buffer(read_only: bool) -> wgpu::BindingType {
    wgpu::BindingType::Buffer {
        ty: wgpu::BufferBindingType::Storage { read_only },
        has_dynamic_offset: false,
        min_binding_size: None,
    }
}

/// A filterable float 2D texture.
pub fn texture_2d() -> wgpu::BindingType {
    wgpu::BindingType::Texture {
        sample_type: wgpu::TextureSampleType::Float { filterable: true },
        view_dimension: wgpu::TextureViewDimension::D2,
        multisampled: false,
    }
}

/// A filterable float 2D texture array.
pub fn texture_2d_array() -> wgpu::BindingType {
    wgpu::BindingType::Texture {
        sample_type: wgpu::TextureSampleType::Float { filterable: true },
        view_dimension: wgpu::TextureViewDimension::D2Array,
        multisampled: false,
    }
}

/// A filterable float cube texture.
pub fn texture_cube() -> wgpu::BindingType {
    wgpu::BindingType::Texture {
        sample_type: wgpu::TextureSampleType::Float { filterable: true },
        view_dimension: wgpu::TextureViewDimension::Cube,
        multisampled: false,
    }
}

/// A filtering sampler.
pub fn filtering_sampler() -> wgpu::BindingType {
    wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering)
}

/// A texture of type `texture` at `binding` and its filtering sampler at `binding + 1`,
/// both visible to `visibility`.
pub fn texture_and_sampler(
    binding: u32,
    visibility: wgpu::ShaderStages,
    texture: wgpu::BindingType,
) -> Vec<wgpu::BindGroupLayoutEntry> {
    vec![
        layout_entry(binding, visibility, texture),
        layout_entry(binding + 1, visibility, filtering_sampler()),
    ]
}

/// Bind group entries from `(binding, resource)` pairs.
pub fn bind_entries<'a>(
    resources: &[(u32, wgpu::BindingResource<'a>)],
) -> Vec<wgpu::BindGroupEntry<'a>> {
    resources
        .iter()
        .map(|(binding, resource)| wgpu::BindGroupEntry {
            binding: *binding,
            resource: resource.clone(),
        })
        .collect()
}
