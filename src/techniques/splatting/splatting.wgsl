// Texture splatting (techniques.md §1). CPU twin: `techniques::splatting::splat_weights`.

const HEIGHT_BLEND_DEPTH: f32 = 0.2;

// The material's four layers as one texture array, in the material group
// (`splatting::layers::SplatLayers`, a material input).
@group(2) @binding(13) var splat_layers: texture_2d_array<f32>;
@group(2) @binding(14) var splat_layers_sampler: sampler;

// w = control / sum(control) (layer 0 when all zero); with height blending, layer alphas
// lift the weights and only those within HEIGHT_BLEND_DEPTH of the top survive.
fn splat_weights(control: vec4f, heights: vec4f, height_blend: bool) -> vec4f {
    let c = max(control, vec4f(0.0));
    let sum = c.x + c.y + c.z + c.w;
    var w = vec4f(1.0, 0.0, 0.0, 0.0);
    if sum > 1e-6 {
        w = c / sum;
    }
    if height_blend {
        let lifted = w + heights;
        let top = max(max(lifted.x, lifted.y), max(lifted.z, lifted.w)) - HEIGHT_BLEND_DEPTH;
        let sharp = max(lifted - vec4f(top), vec4f(0.0)) * select(vec4f(0.0), vec4f(1.0), w > vec4f(0.0));
        let s = sharp.x + sharp.y + sharp.z + sharp.w;
        if s > 1e-6 {
            w = sharp / s;
        }
    }
    return w;
}
