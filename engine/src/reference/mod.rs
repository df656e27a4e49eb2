//! The double-precision CPU reference raycaster: the accuracy oracle for the
//! GPU renderer, and the image comparison that measures against it. It shares
//! no code with the shaders; both implement the image model below, which is
//! the contract between them. Plain f64 maths; no GPU code here.
//!
//! # Image model
//!
//! - **Rays.** The image is `w × h` pixels, pixel `(px, py)`, row 0 at the
//!   top, pixels square. Its ray goes through the pixel's centre: from the
//!   camera's eye, target, up and vertical field of view (perspective: from
//!   the eye, the image plane at distance 1 spanning `2 · tan(fov / 2)`
//!   vertically) or view height (orthographic: parallel to the view axis
//!   from the plane through the eye), with the image's centre on the axis
//!   from eye to target; origin `o`, unit direction `d`, in patient mm. The
//!   reference builds these rays itself (`raycast::camera`), not with
//!   `scene::Camera`'s functions that also build the GPU's matrices. `t` is the distance along the ray in mm (from the
//!   eye plane for orthographic cameras).
//! - **Datasets and regions.** A scene has up to four datasets, dataset 0
//!   the context's volume, each with its own `index_to_patient` (any
//!   registration already folded in), and regions in priority order, first
//!   highest, each = a dataset, a transfer function, a shading (or none) and
//!   an ownership test; the context (the scene's own volume, transfer
//!   function and `quality.shading`) is the last, lowest-priority region.
//!   A plain volume ([`render`]) is the context alone.
//! - **Domain.** A dataset occupies the box `[-0.5, dims - 0.5]³` in its
//!   index space (voxel extents), mapped to patient space by its
//!   `index_to_patient`. Its interval `[t0, t1]` = ray ∩ box, by a slab test
//!   in index space: `o` and `d` are transformed by the inverse affine, and
//!   `t` stays the patient-space parameter because the map is affine. An
//!   axis along which the ray does not move excludes it if the origin is
//!   outside that slab (faces count as inside) and constrains nothing
//!   otherwise. The ray's domain `U` is the union, over the regions'
//!   datasets, of `[max(t0, camera.near), t1]`, dropping empty ones; the ray
//!   is empty if `U` is.
//! - **Value.** At a point, transform to the dataset's index space `q`,
//!   clamp `q` to `[0, dims - 1]` per axis (GPU `CLAMP_TO_EDGE` with texel
//!   centres), and interpolate the physical values `volume.value(i, j, k)`
//!   (`raw · slope + intercept`) trilinearly.
//! - **Samples.** Step `h = quality.step_voxels · min_spacing` of the
//!   context's volume, in mm, for every region. The global sample grid is
//!   `s_k = (k + j) · h` for integer `k`, with the grid offset `j ∈ [0, 1)`
//!   (0 unless given). Sample `k` owns the cell `[s_k - h/2, s_k + h/2]`.
//!   The ray is cut into pieces = cells ∩ `U`; a piece of length `L > 0`
//!   (summed over the parts of `U` the cell meets) is represented by the
//!   sample at `s_k`, which may lie up to `h/2` outside `U` (it is still
//!   sampled there, with the clamping above). `k` runs from the cell holding
//!   the start of `U` to the cell holding its end, front to back.
//! - **Ownership.** Each piece belongs to one region, decided in f64 at
//!   `t_own`, the point of the piece nearest `s_k` (`s_k` itself except in
//!   a cell that `U` cuts): the first region in priority order that owns
//!   it, or none (the piece then adds nothing). A **lens** region owns it
//!   if `lens.contains(o + t_own · d)` (the exact shape). A **hull** region
//!   owns it if `t_own` is within its dataset's interval and `k` lies between
//!   the first and the last cell of the ray, among those with a piece whose
//!   `t_own` is within that interval, whose value in that dataset at `s_k`
//!   is at least `tf.transparent_below()` (never, if that is `None`): the
//!   span along the ray of the GPU's conservative proxy hull, shrunk onto
//!   the iso-surface. A **selection** (volume editing) owns it if `t_own`
//!   is within its dataset's interval, `k` is at or after the context's
//!   front surface cell `k_s` (the first cell of the ray, as for a hull, at
//!   or above the context's `tf.transparent_below()`; never if `None`), and
//!   `t_own < c`, the carving depth: `c` starts at the iso crossing
//!   between `s_{k_s - 1}` and `s_{k_s}` (bisection on the trilinear value
//!   along the ray; `s_{k_s}` if the value at `s_{k_s - 1}` is not below
//!   the iso value, or for a box proxy) and each brush
//!   pose in order whose lens contains `o + c · d` sets `c` to where the
//!   ray leaves that lens (if later). It is the part of the ray that the
//!   brush took from the front surface, as the GPU's deformed mesh gives it.
//!   The **context** owns it if `t_own` is within its
//!   dataset's interval. A cell is not split at region boundaries: its
//!   owner takes the whole piece; as the step shrinks this converges to the
//!   GPU's exact split at the boundaries.
//! - **Composite mode.** With the owner's dataset, transfer function and
//!   shading: `(r, g, b, a) = tf.eval(value at s_k)`;
//!   `α = corrected_opacity(a, L, quality.opacity_unit_mm)`; colour
//!   `c = (r, g, b)`, shaded if the region's shading is `Some`:
//!   - gradient by central differences of the (clamped, trilinear) value field
//!     at ±1 voxel along each index axis, divided by 2 (value per voxel), then
//!     `g = D^{-T} g_index` with `D` the 3×3 linear part of `index_to_patient`
//!     (value per mm);
//!     with `quality.gradient = forward`, `g_index` is the forward difference
//!     `value(q + e) - value(q)` instead; with `volume`, the gradient volume's
//!     (`raycast::gradient_volume`): at every voxel centre the differences
//!     `v(i+1) - v(i-1)` (indices clamped), divided by the dataset's largest
//!     |difference| `m`, coded `round(511 s) + 512` (10 bits), the codes
//!     interpolated trilinearly at `q` (clamped as values are), decoded
//!     `(c - 512) / 511 · m` and divided by 2;
//!   - if `|g| < 1e-3 · (hi - lo)` per mm, with `(lo, hi) = tf.domain()`, `c`
//!     stays unshaded; otherwise `n = g / |g|`, `ndl = |n · d|` (two-sided
//!     headlight: light and view along `-d`) and
//!     `c = clamp(c · (ambient + diffuse · ndl) + specular · ndl^shininess, 0, 1)`
//!     per channel (white specular).
//!
//!   Front to back, premultiplied: `C += (1 - A) · α · c`, `A += (1 - A) · α`.
//!   Early ray termination: stop after the sample at which
//!   `A >= quality.ert_threshold`. The pixel is `(C.r, C.g, C.b, A)`.
//! - **MIP mode.** Each owned piece's value is mapped by its owner's
//!   transfer function domain `(lo, hi)` to `clamp((value - lo) / (hi - lo),
//!   0, 1)`; `m` = the largest of these over the ray; the pixel is
//!   `(m, m, m, 1)` if the ray has at least one owned piece, else
//!   `(0, 0, 0, 0)`. With one region this is the largest value, mapped.
//! - **Background.** Rays that miss are `(0, 0, 0, 0)`.
//!
//! # Guarantees and limits
//!
//! - No NaN or Inf in any pixel, for any input: every pixel channel is in
//!   [0, 1]. Voxel values that are NaN are looked up as the transfer
//!   function's first point, ignored by MIP, and leave a sample unshaded.
//! - `quality.step_voxels` is clamped to [`STEP_VOXELS_LIMITS`]
//!   (1e-4 to 100 voxels, the scene file's range); a step that is not a
//!   positive number becomes 1e-4. Shading parameters that are not finite
//!   count as 0, and a negative shininess as 0.
//! - A ray takes at most [`MAX_STEPS_PER_RAY`] (10⁷) samples; a longer ray
//!   is cut there and counted in [`RefImage::truncated_rays`], so a caller
//!   can tell the image is not the model's.
//! - `quality.jitter` is not read: the GPU's per-pixel hash is no part of
//!   the model. Comparisons turn jitter off on the GPU and give both sides
//!   the same grid offset.
//! - A volume whose voxel count does not match its dims, with a zero
//!   dimension, or with a singular affine renders as background, and so
//!   does a scene where a region reads such a dataset or one that does not
//!   exist.
//! - Rows are rendered in parallel on all available cores with
//!   `std::thread::scope`; the result does not depend on the thread count.

mod compare;
mod raycast;
#[cfg(test)]
mod scene_tests;

pub use compare::{compare, percentile, percentile_of_sorted, Channel, CompareError, ImageError};
pub use raycast::{render, render_edited, render_scene, RefImage, MAX_STEPS_PER_RAY, STEP_VOXELS_LIMITS};
