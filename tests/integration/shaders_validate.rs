//! Every shader in `shaders/`, as the kernel table composes it (its prelude first), parses and
//! validates with naga (no GPU needed), has a compute entry point `main` within the limits the
//! device is opened with, has a Rust twin of the same stem in `src/kernels_cpu/`, and binds
//! buffers whose layouts match the twin's structs.

use naga::valid::{Capabilities, ValidationFlags, Validator};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tecpiv::gpu::kernels::Kernel;
use tecpiv::kernels_cpu::{
    bspline_prefilter, correlate_fused, cross_spectrum, deform, enhance_affine, enhance_blur,
    enhance_clahe, enhance_histogram, enhance_minmax, enhance_moments, enhance_pointwise,
    enhance_wiener, extract_windows, fft, median_test, peak_fit,
};

/// Size of the type at (binding) of each shader: the whole struct for uniforms, the element
/// stride for runtime-sized storage arrays.
fn expected_layouts() -> BTreeMap<&'static str, Vec<(u32, usize)>> {
    use std::mem::size_of;
    let c32 = size_of::<tecpiv::kernels_cpu::Complex32>();
    BTreeMap::from([
        (
            "fft",
            vec![(0, size_of::<fft::FftParams>()), (1, c32), (2, c32)],
        ),
        (
            "extract_windows",
            vec![
                (0, size_of::<extract_windows::ExtractParams>()),
                (1, 4),
                (2, 4),
                (3, c32),
                (4, size_of::<extract_windows::WindowStats>()),
                (5, size_of::<[i32; 2]>()),
            ],
        ),
        (
            "cross_spectrum",
            vec![
                (0, size_of::<cross_spectrum::SpectrumParams>()),
                (1, c32),
                (2, c32),
            ],
        ),
        (
            "column_spectrum",
            vec![
                (0, size_of::<cross_spectrum::SpectrumParams>()),
                (1, c32),
                (2, c32),
                (3, c32),
            ],
        ),
        (
            "peak_fit",
            vec![
                (0, size_of::<peak_fit::PeakParams>()),
                (1, c32),
                (2, size_of::<extract_windows::WindowStats>()),
                (3, size_of::<peak_fit::PeakResult>()),
            ],
        ),
        (
            "correlate_fused",
            vec![
                (0, size_of::<correlate_fused::FusedParams>()),
                (1, 4),
                (2, 4),
                (3, size_of::<[i32; 2]>()),
                (4, c32),
                (5, c32),
                (6, size_of::<peak_fit::PeakResult>()),
            ],
        ),
        (
            "bspline_prefilter",
            vec![(0, size_of::<bspline_prefilter::PrefilterParams>()), (1, 4)],
        ),
        (
            "deform",
            vec![
                (0, size_of::<deform::DeformParams>()),
                (1, 4),
                (2, 4),
                (3, 4),
                (4, 4),
            ],
        ),
        (
            "enhance_minmax",
            vec![
                (0, size_of::<enhance_minmax::MinMaxParams>()),
                (1, 4),
                (2, 8),
            ],
        ),
        (
            "enhance_affine",
            vec![
                (0, size_of::<enhance_affine::AffineParams>()),
                (1, 4),
                (2, 8),
            ],
        ),
        (
            "enhance_blur",
            vec![
                (0, size_of::<enhance_blur::BlurParams>()),
                (1, 4),
                (2, 4),
                (3, 4),
                (4, 4),
            ],
        ),
        (
            "enhance_pointwise",
            vec![
                (0, size_of::<enhance_pointwise::PointwiseParams>()),
                (1, 4),
                (2, 4),
                (3, 4),
            ],
        ),
        (
            "enhance_moments",
            vec![
                (0, size_of::<enhance_moments::MomentsParams>()),
                (1, 4),
                (2, size_of::<[f32; 4]>()),
            ],
        ),
        (
            "enhance_histogram",
            vec![
                (0, size_of::<enhance_histogram::HistogramParams>()),
                (1, 4),
                (2, 4),
            ],
        ),
        (
            "enhance_wiener",
            vec![
                (0, size_of::<enhance_wiener::WienerParams>()),
                (1, 4),
                (2, 4),
            ],
        ),
        (
            "enhance_clahe",
            vec![
                (0, size_of::<enhance_clahe::ClaheParams>()),
                (1, 4),
                (2, size_of::<[f32; 4]>()),
                (3, 4),
                (4, 4),
                (5, 4),
                (6, 4),
            ],
        ),
        (
            "median_test",
            vec![
                (0, size_of::<median_test::MedianParams>()),
                (1, 4),
                (2, 4),
                (3, 4),
                (4, 4),
                (5, 4),
            ],
        ),
    ])
}

/// The kernel of file stem `stem` in the table.
fn kernel(stem: &str) -> Kernel {
    *Kernel::ALL
        .iter()
        .find(|k| k.name() == stem)
        .unwrap_or_else(|| panic!("shaders/{stem}.wgsl is not in the kernel table"))
}

fn shaders() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    crate::fixtures::files_with_extension(&dir, "wgsl")
}

#[test]
fn every_shader_validates_and_matches_its_twin() {
    let files = shaders();
    assert!(files.len() >= 4, "{files:?}");
    let expected = expected_layouts();
    for path in &files {
        let stem = path.file_stem().unwrap().to_str().unwrap();
        let src = kernel(stem).source();
        let module = naga::front::wgsl::parse_str(src)
            .unwrap_or_else(|e| panic!("{}:\n{}", path.display(), e.emit_to_string(src)));
        let info = Validator::new(ValidationFlags::all(), Capabilities::default())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
        drop(info);

        let twin = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("src/kernels_cpu")
            .join(format!("{stem}.rs"));
        assert!(twin.exists(), "{stem}.wgsl has no twin {}", twin.display());

        let entry: Vec<_> = module.entry_points.iter().collect();
        assert_eq!(entry.len(), 1, "{stem}: one entry point");
        let ep = entry[0];
        assert_eq!(ep.name, "main", "{stem}");
        assert_eq!(ep.stage, naga::ShaderStage::Compute, "{stem}");
        let invocations: u32 = ep.workgroup_size.iter().product();
        assert!(invocations <= 256, "{stem}: {invocations} invocations");

        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).unwrap();
        let workgroup_bytes: u32 = module
            .global_variables
            .iter()
            .filter(|(_, g)| g.space == naga::AddressSpace::WorkGroup)
            .map(|(_, g)| layouter[g.ty].size)
            .sum();
        if stem == "correlate_fused" {
            // The plane at its largest (the override's default) and the reductions: what the
            // host compares with the device's limit before it picks this kernel.
            let n = (correlate_fused::MAX_PLANE_VALUES as f64).sqrt() as usize;
            assert_eq!(
                workgroup_bytes as u64,
                correlate_fused::workgroup_bytes(n, n),
                "{stem}: workgroup memory vs its twin's"
            );
        } else {
            assert!(
                workgroup_bytes <= 8 * 1024,
                "{stem}: {workgroup_bytes} B of workgroup memory"
            );
        }

        let want = expected
            .get(stem)
            .unwrap_or_else(|| panic!("{stem}: no expected layout in this test"));
        let mut bound = Vec::new();
        for (_, g) in module.global_variables.iter() {
            let Some(binding) = &g.binding else { continue };
            assert_eq!(binding.group, 0, "{stem}");
            // Runtime-sized arrays: the element stride; everything else: its whole size.
            let size = match &module.types[g.ty].inner {
                naga::TypeInner::Array {
                    stride,
                    size: naga::ArraySize::Dynamic,
                    ..
                } => *stride,
                _ => layouter[g.ty].size,
            };
            bound.push((binding.binding, size as usize));
        }
        bound.sort();
        assert_eq!(
            &bound, want,
            "{stem}: (binding, size) of the shader vs the twin"
        );
    }
}

/// The named constants of a shader (with its prelude) and their values (scalar literals only,
/// as the kernels use).
fn shader_constants(stem: &str) -> BTreeMap<String, f64> {
    let module = naga::front::wgsl::parse_str(kernel(stem).source()).unwrap();
    let mut out = BTreeMap::new();
    for (_, c) in module.constants.iter() {
        let Some(name) = &c.name else { continue };
        let value = match module.global_expressions[c.init] {
            naga::Expression::Literal(l) => match l {
                naga::Literal::U32(v) => v as f64,
                naga::Literal::I32(v) => v as f64,
                naga::Literal::F32(v) => v as f64,
                naga::Literal::Bool(v) => v as u8 as f64,
                other => panic!("{stem}: constant {name} is a {other:?}"),
            },
            ref other => panic!("{stem}: constant {name} is not a literal: {other:?}"),
        };
        out.insert(name.clone(), value);
    }
    out
}

/// Every constant of every shader equals its twin's, or is listed as the shader's own (a
/// workgroup size, which the twin has no use for): a constant added to a shader without its
/// twin's counterpart fails here.
#[test]
fn shader_constants_equal_their_twins() {
    let twin: BTreeMap<&str, Vec<(&str, f64)>> = BTreeMap::from([
        (
            "bspline_prefilter",
            vec![
                ("AXIS_COLUMNS", bspline_prefilter::AXIS_COLUMNS as f64),
                ("AXIS_ROWS", bspline_prefilter::AXIS_ROWS as f64),
            ],
        ),
        (
            "deform",
            vec![
                ("INTERP_BILINEAR", deform::INTERP_BILINEAR as f64),
                ("INTERP_BICUBIC", deform::INTERP_BICUBIC as f64),
                ("INTERP_BSPLINE5", deform::INTERP_BSPLINE5 as f64),
            ],
        ),
        (
            "enhance_affine",
            vec![("MODE_INVERT", enhance_affine::MODE_INVERT as f64)],
        ),
        (
            "enhance_blur",
            vec![
                ("AXIS_ROWS", enhance_blur::AXIS_ROWS as f64),
                (
                    "AXIS_COLUMNS_SUBTRACT",
                    enhance_blur::AXIS_COLUMNS_SUBTRACT as f64,
                ),
                (
                    "AXIS_COLUMNS_HIGHPASS",
                    enhance_blur::AXIS_COLUMNS_HIGHPASS as f64,
                ),
                ("BLOCK", enhance_blur::BLOCK as f64),
            ],
        ),
        (
            "enhance_pointwise",
            vec![
                ("MODE_SQUARE", enhance_pointwise::MODE_SQUARE as f64),
                ("MODE_DIVIDE_STD", enhance_pointwise::MODE_DIVIDE_STD as f64),
                ("MODE_CAP", enhance_pointwise::MODE_CAP as f64),
            ],
        ),
        (
            "enhance_histogram",
            vec![
                ("MODE_COARSE", enhance_histogram::MODE_COARSE as f64),
                ("HALF_BINS", enhance_histogram::HALF_BINS as f64),
            ],
        ),
        (
            "enhance_wiener",
            vec![("MODE_VARIANCE", enhance_wiener::MODE_VARIANCE as f64)],
        ),
        (
            "enhance_clahe",
            vec![
                ("BINS", enhance_clahe::BINS as f64),
                ("MODE_HISTOGRAM", enhance_clahe::MODE_HISTOGRAM as f64),
                ("MODE_CDF", enhance_clahe::MODE_CDF as f64),
            ],
        ),
        (
            "median_test",
            vec![
                ("VALID", median_test::VALID as f64),
                ("REJECTED", median_test::REJECTED as f64),
                ("UNTESTED", median_test::UNTESTED as f64),
                ("COMBINE_NORM", median_test::COMBINE_NORM as f64),
                ("MIN_NEIGHBOURS", median_test::MIN_NEIGHBOURS as f64),
                ("MAX_GROWTH", median_test::MAX_GROWTH as f64),
                ("MAX_NEIGHBOURS", median_test::MAX_NEIGHBOURS as f64),
                ("THREADS", median_test::THREADS as f64),
            ],
        ),
        (
            "correlate_fused",
            vec![
                ("MAX_PLANE_VALUES", correlate_fused::MAX_PLANE_VALUES as f64),
                ("PER_THREAD", correlate_fused::PER_THREAD as f64),
            ],
        ),
        (
            "peak_fit",
            vec![
                ("SUBPIXEL_GAUSS2D", peak_fit::SUBPIXEL_GAUSS2D as f64),
                ("SUBPIXEL_SMOOTH", peak_fit::SUBPIXEL_SMOOTH as f64),
                ("SMOOTH_RADIUS", peak_fit::SMOOTH_RADIUS as f64),
                ("SMOOTH_SIGMA", peak_fit::SMOOTH_SIGMA as f64),
                ("SMOOTH_STEPS", peak_fit::SMOOTH_STEPS as f64),
                ("MAX_SUBPIXEL", peak_fit::MAX_SUBPIXEL as f64),
                ("LOWEST", f32::MIN as f64),
                ("F32_MIN_POSITIVE", f32::MIN_POSITIVE as f64),
            ],
        ),
    ]);
    // The constants of each prelude, in every kernel that opts into it.
    let prelude: BTreeMap<&str, Vec<(&str, f64)>> = BTreeMap::from([
        (
            "correlation",
            vec![
                ("STATUS_VALID", peak_fit::STATUS_VALID as f64),
                (
                    "STATUS_NO_CORRELATION",
                    peak_fit::STATUS_NO_CORRELATION as f64,
                ),
            ],
        ),
        ("enhance", vec![("THREADS", enhance_minmax::THREADS as f64)]),
        ("invocation", vec![]),
        (
            "fft",
            vec![
                ("GROUP_VALUES", fft::GROUP_VALUES as f64),
                ("FFT_THREADS", fft::THREADS as f64),
            ],
        ),
        ("window", vec![]),
        (
            "peak",
            vec![
                ("SUBPIXEL_GAUSS2D", peak_fit::SUBPIXEL_GAUSS2D as f64),
                ("SUBPIXEL_SMOOTH", peak_fit::SUBPIXEL_SMOOTH as f64),
                ("SMOOTH_RADIUS", peak_fit::SMOOTH_RADIUS as f64),
                ("SMOOTH_SIGMA", peak_fit::SMOOTH_SIGMA as f64),
                ("SMOOTH_STEPS", peak_fit::SMOOTH_STEPS as f64),
                ("MAX_SUBPIXEL", peak_fit::MAX_SUBPIXEL as f64),
                ("LOWEST", f32::MIN as f64),
                ("F32_MIN_POSITIVE", f32::MIN_POSITIVE as f64),
            ],
        ),
    ]);
    let own: BTreeMap<&str, Vec<&str>> = BTreeMap::from([
        ("enhance_minmax", vec!["PER_THREAD"]),
        ("enhance_blur", vec!["TILE_VALUES"]),
        ("enhance_moments", vec!["PER_THREAD"]),
        ("extract_windows", vec!["THREADS"]),
        ("peak_fit", vec!["THREADS"]),
        ("correlate_fused", vec!["THREADS"]),
    ]);
    for path in shaders() {
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        let consts = shader_constants(&stem);
        let mut pairs = twin.get(stem.as_str()).cloned().unwrap_or_default();
        for p in kernel(&stem).preludes() {
            pairs.extend(prelude[p].iter().cloned());
        }
        for (name, value) in &pairs {
            let Some(&v) = consts.get(*name) else {
                panic!("shaders/{stem}.wgsl has no constant {name} (its twin has)");
            };
            let tol = 1e-6 * value.abs().max(1e-300);
            assert!(
                (v - value).abs() <= tol,
                "shaders/{stem}.wgsl: {name} = {v}, its twin's = {value}"
            );
        }
        let listed = own.get(stem.as_str()).cloned().unwrap_or_default();
        for name in consts.keys() {
            assert!(
                pairs.iter().any(|(n, _)| n == name) || listed.contains(&name.as_str()),
                "shaders/{stem}.wgsl: constant {name} has no twin counterpart in this test"
            );
        }
    }
    // The min/max kernel's group covers THREADS × PER_THREAD values, the twin's GROUP_VALUES.
    let mm = shader_constants("enhance_minmax");
    assert_eq!(
        (mm["THREADS"] * mm["PER_THREAD"]) as usize,
        enhance_minmax::GROUP_VALUES
    );
    // The fused kernel's invocations hold the largest plane between them.
    let fu = shader_constants("correlate_fused");
    assert_eq!(
        (fu["THREADS"] * fu["PER_THREAD"]) as usize,
        correlate_fused::MAX_PLANE_VALUES
    );
    let mo = shader_constants("enhance_moments");
    assert_eq!(
        (mo["THREADS"] * mo["PER_THREAD"]) as usize,
        enhance_moments::GROUP_VALUES
    );
}

/// The kernel table names every shader file once, and its embedded sources are the files,
/// each after the prelude it names.
#[test]
fn kernel_table_lists_every_shader() {
    let mut table: Vec<&str> = Kernel::ALL.iter().map(|k| k.name()).collect();
    table.sort_unstable();
    let files: Vec<String> = shaders()
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(table, files);
    let read = |name: String| {
        std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("shaders")
                .join(name),
        )
        .unwrap()
    };
    for k in Kernel::ALL {
        let prelude: String = k
            .preludes()
            .iter()
            .map(|p| read(format!("prelude/{p}.wgsl")))
            .collect();
        let file = read(format!("{}.wgsl", k.name()));
        assert_eq!(k.source(), prelude + &file, "{k:?}");
    }
}
