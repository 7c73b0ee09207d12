//! Render one frame of a scene headless (wgpu; lavapipe where there is no GPU) into a PNG:
//! the three-LOD crowd renderer with shadows, no window.
//!
//! ```text
//! cargo run --release --example render_headless -- [SCENE.ron] [OUT.png]
//! ```
//! The first run builds the human asset database (`out/assets.db`, about a minute).

use std::path::PathBuf;

use crowdpatch::crowd::assets::AssetDb;
use crowdpatch::render::{BakeOptions, Headless, PreparedScene};
use crowdpatch::render::{SceneDesc, Skinning};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut args = std::env::args().skip(1);
    let scene = args
        .next()
        .filter(|a| !a.is_empty())
        .map_or_else(|| root.join("templates/scenes/three_lods.ron"), PathBuf::from);
    let out = args.next().map_or_else(|| std::env::temp_dir().join("crowdpatch-frame.png"), PathBuf::from);
    let desc = SceneDesc::load(&scene)?;
    std::fs::create_dir_all(root.join("out"))?;
    let assets = AssetDb::open_or_build(&root.join("out/assets.db"))?.assets;
    let prepared = PreparedScene::new(&desc, &assets, None)?; // None: the scene's own clock
    let mut headless =
        Headless::new(&assets, &prepared.kits_in_use(), &BakeOptions::default(), Skinning::VertexShader, (640, 360))?;
    let (image, stats) = headless.shot(&assets, &prepared, &prepared.settings)?;
    image.save(&out)?;
    println!(
        "{}: {} humans per level {:?} on {}",
        out.display(),
        stats.per_level.iter().sum::<u32>(),
        stats.per_level,
        headless.ctx.adapter_summary()
    );
    Ok(())
}
