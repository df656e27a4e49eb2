//! Volume editing on the GPU: the brush pass moves a selection's deformable
//! mesh, the selection region erases what lies between its two meshes, and
//! undo / redo restore the positions bit for bit.

use glam::{DQuat, DVec3};
use loupe_engine::render::{hull_for, region_descs, scene_datasets, InsideTest, Method, RegionDesc, Renderer};
use loupe_engine::scene::{
    demo_transfer_function, ColorPoint, IntervalSource, Lens, OpacityPoint, Region, Shape, TransferFunction,
};
use loupe_engine::volume::shepp_logan;
use loupe_tests::{scene_of, Validated};

fn clear() -> TransferFunction {
    TransferFunction::new(vec![ColorPoint { x: 0.0, rgb: [0.0; 3] }], vec![OpacityPoint { x: 0.0, a: 0.0 }]).unwrap()
}

#[test]
fn erasing_with_a_sphere_undo_and_redo() {
    let v = Validated::new();
    let ctx = v.ctx();
    let vol = shepp_logan([48; 3], [4.0; 3]);
    let tf = demo_transfer_function();
    let brush =
        Lens { shape: Shape::Sphere { radius: 30.0 }, center: DVec3::new(0.0, -80.0, 0.0), rotation: DQuat::IDENTITY };
    // The lens is also a (see-through) region, so the depth test has its layer.
    let lens_region = Region {
        name: "brush".into(),
        source: IntervalSource::Lens(brush.clone()),
        dataset: 0,
        tf: demo_transfer_function(),
        shading: None,
    };
    let scene = scene_of(vol.clone(), tf.clone(), vec![lens_region], vec![], 48);
    let mut regions: Vec<RegionDesc> = region_descs(&scene, &|_, _| {});
    let hull = hull_for(&vol, &tf, 8000, &|_, _| {});
    // The selection (erase: transparent) goes first, above the lens.
    regions.insert(
        0,
        RegionDesc {
            name: "erased".into(),
            mesh: hull.clone(),
            mesh_to_patient: vol.index_to_patient,
            dataset: 0,
            tf: clear(),
            shading: None,
            lens: None,
            deformed: Some(hull.positions.clone()),
        },
    );
    for test in [InsideTest::Analytic, InsideTest::Depth] {
        let mut r =
            Renderer::with_regions(ctx, &scene_datasets(&scene), regions.clone(), 48, 48, Method::Segmented).unwrap();
        let before = r.render(ctx, &scene.camera, &scene.quality).unwrap();
        let original = r.selection_positions(0).unwrap();
        let moved = r.brush(ctx, 0, &brush, Some(1), &scene.camera, test).unwrap();
        assert!(!moved.is_empty(), "{test:?}: the brush moved nothing");
        let after_positions = r.selection_positions(0).unwrap();
        for (i, old) in &moved {
            assert_eq!(original[*i as usize], *old, "{test:?}: the undo entry holds the old position");
        }
        let after = r.render(ctx, &scene.camera, &scene.quality).unwrap();
        assert_eq!(after.nonfinite_count(), 0);
        let changed = before.pixels.iter().zip(&after.pixels).filter(|(a, b)| (a[0] - b[0]).abs() > 1e-3).count();
        println!("{test:?}: {} vertices moved, {changed} pixels changed", moved.len());
        assert!(changed > 20, "{test:?}: erasing changed only {changed} pixels");
        // Pixels far from the lens (the image corners' columns) are untouched.
        for y in 0..48 {
            for x in [0usize, 1, 46, 47] {
                assert_eq!(before.pixels[y * 48 + x], after.pixels[y * 48 + x]);
            }
        }
        // Undo: the old positions back; the image as before, bit for bit.
        let mut undone = after_positions.clone();
        for (i, old) in &moved {
            undone[*i as usize] = *old;
        }
        assert_eq!(undone, original);
        r.set_selection_positions(0, &undone).unwrap();
        let again = r.render(ctx, &scene.camera, &scene.quality).unwrap();
        assert_eq!(again.pixels, before.pixels, "{test:?}: undo did not restore the image");
        // Redo, then undo once more.
        r.set_selection_positions(0, &after_positions).unwrap();
        assert_eq!(r.selection_positions(0).unwrap(), after_positions);
        let redone = r.render(ctx, &scene.camera, &scene.quality).unwrap();
        assert_eq!(redone.pixels, after.pixels);
        r.set_selection_positions(0, &original).unwrap();
        assert_eq!(r.selection_positions(0).unwrap(), original);
        // A lens wholly outside the volume moves nothing.
        let far = Lens { center: DVec3::new(1000.0, 0.0, 0.0), ..brush.clone() };
        assert!(r.brush(ctx, 0, &far, None, &scene.camera, InsideTest::Analytic).unwrap().is_empty());
        r.destroy(ctx);
    }
    v.finish();
}
