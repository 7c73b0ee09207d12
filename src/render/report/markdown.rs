//! The render report as markdown (its tables) and as plots.

use super::rows::RenderReport;
use super::statistic::Statistic;
use crate::report::{Panel, Series, markdown_table};

/// A measured number, or "—" for one that was not measured.
fn opt(x: Option<f64>, digits: usize) -> String {
    crate::stats::measured(x, digits)
}

fn f(x: f64, digits: usize) -> String {
    if x.is_infinite() { "ref".into() } else { format!("{x:.digits$}") }
}

/// The report as markdown.
#[must_use]
pub fn render_markdown(r: &RenderReport) -> String {
    let mut s = format!(
        "# Rendering: accuracy against time\n\nMeasured by `crowdpatch report render` on **{}** at {} × {} \
         (GPU times from timestamp queries: {}). Every time is the {} per configuration, after one \
         warm-up frame; \"—\" is a time not measured (a pass not recorded, or no GPU timestamps). PSNR and \
         silhouette IoU are against the all-deformable render (finest mesh LOD for everyone) of the same frame; \
         \"mix ×s\" multiplies the default LOD distances (deformable 6/10/15/20 m, rigid 40 m) by s, \
         impostors beyond.\n\n",
        r.adapter,
        r.width,
        r.height,
        if r.timestamps { "yes" } else { "no — the adapter has none; GPU columns are \"—\"" },
        Statistic::describe(r.frames as usize)
    );
    s.push_str(&rows_table(r));
    s.push_str("\n## The book's Table 7.1, \"max displayable at 30 Hz\", measured\n\nGPU cost per human from the all-X rows (slope between the smallest and the largest crowd), the fixed cost per frame, and the crowd that fits 33.3 ms — with the fixed cost (ground, shadow map clear and fill at this resolution) and without it, the book's sense of the column. The last three columns are the book's others, measured on the asset database (`report assets`).\n\n");
    s.push_str(&displayable_table(r));
    s.push_str(&shadow_section(r));
    s.push_str("\n## Skinning: vertex shader or compute pre-pass\n\nThe same frame with deformable meshes skinned in the vertex shader of every pass (shadow and main) or once in a compute pass whose output both passes draw.\n\n");
    s.push_str(&skinning_table(r));
    s.push_str(&format!(
        "\n## Impostor atlases\n\n{} keyframes baked (the plain walks in use), each a {} × {} normal map and a {} × {} UV map (RGBA8): {:.1} MB on the GPU, baked in {:.2} s.\n",
        r.impostor_keyframes, r.atlas.0, r.atlas.1, r.atlas.0, r.atlas.1, r.atlas_mb, r.bake_seconds
    ));
    s
}

/// One row per measured configuration, with its speed-up over all-deformable.
fn rows_table(r: &RenderReport) -> String {
    markdown_table(
        &[
            "humans",
            "mode",
            "deformable",
            "rigid",
            "impostor",
            "draws",
            "GPU ms",
            "speed-up",
            "shadow ms",
            "main ms",
            "CPU select ms",
            "CPU animate ms",
            "CPU record ms",
            "PSNR dB",
            "silhouette IoU",
        ],
        2,
        r.rows.iter().map(|row| {
            let base = r.rows.iter().find(|b| b.humans == row.humans && b.mode == "deformable").and_then(|b| b.gpu_ms);
            let l = row.per_level;
            vec![
                row.humans.to_string(),
                row.mode.clone(),
                (l[0] + l[1] + l[2] + l[3]).to_string(),
                l[4].to_string(),
                l[5].to_string(),
                row.draw_calls.to_string(),
                opt(row.gpu_ms, 1),
                match (base, row.gpu_ms) {
                    (Some(b), Some(g)) if g > 0.0 => format!("{:.1}×", b / g),
                    _ => "—".into(),
                },
                opt(row.gpu_shadow_ms, 1),
                opt(row.gpu_main_ms, 1),
                f(row.cpu_select_ms, 2),
                f(row.cpu_animate_ms, 2),
                f(row.cpu_record_ms, 2),
                f(row.psnr_db, 1),
                f(row.silhouette_iou, 3),
            ]
        }),
    )
}

/// The book's Table 7.1 columns per representation.
fn displayable_table(r: &RenderReport) -> String {
    markdown_table(
        &[
            "representation",
            "ms per human",
            "fixed ms",
            "max at 30 Hz",
            "max at 30 Hz without the fixed cost",
            "animation Hz",
            "animation MB/s",
            "memory",
        ],
        1,
        r.displayable.iter().map(|d| {
            vec![
                d.representation.clone(),
                opt(d.ms_per_human, 5),
                opt(d.fixed_ms, 1),
                opt(d.max_at_30hz, 0),
                opt(d.max_at_30hz_marginal, 0),
                opt(d.frequency_hz, 0),
                opt(d.mb_per_s, 3),
                d.location.clone().unwrap_or_else(|| "—".into()),
            ]
        }),
    )
}

/// The shadow-quality heading (its reference) and table.
fn shadow_section(r: &RenderReport) -> String {
    let most = |v: Option<u32>| v.map_or_else(|| "—".to_string(), |x| x.to_string());
    let mut s = format!(
        "\n## Shadow quality\n\nThe LOD mix at the default distances; PSNR against the {}² map with {} samples.\n\n",
        most(r.shadows.iter().map(|x| x.size).max()),
        most(r.shadows.iter().map(|x| x.samples).max())
    );
    s.push_str(&markdown_table(
        &["shadow map", "PCF samples", "shadow pass ms", "main pass ms", "PSNR dB"],
        0,
        r.shadows.iter().map(|x| {
            vec![
                format!("{}²", x.size),
                x.samples.to_string(),
                opt(x.gpu_shadow_ms, 1),
                opt(x.gpu_main_ms, 1),
                f(x.psnr_db, 1),
            ]
        }),
    ));
    s
}

/// Vertex-shader skinning against the compute pre-pass per frame.
fn skinning_table(r: &RenderReport) -> String {
    markdown_table(
        &[
            "humans",
            "mode",
            "deformable",
            "vertex shader GPU ms",
            "compute pre-pass GPU ms",
            "of which compute pass ms",
        ],
        2,
        r.skinning.iter().map(|x| {
            vec![
                x.humans.to_string(),
                x.mode.clone(),
                x.deformable.to_string(),
                opt(x.vertex_shader_ms, 1),
                opt(x.compute_ms, 1),
                opt(x.compute_pass_ms, 1),
            ]
        }),
    )
}

/// The plots: speed-up over all-deformable against crowd size per mode; PSNR against GPU time for the sweep; shadow
/// error against shadow time.
#[must_use]
pub fn render_panels(r: &RenderReport) -> Vec<Panel> {
    // Speed-up over all-deformable (a linear axis of GPU ms would show only the reference).
    // Rows without GPU times are left out of the plots (no point at 0).
    let reference = |n: u32| r.rows.iter().find(|x| x.humans == n && x.mode == "deformable").and_then(|x| x.gpu_ms);
    let mut by_mode: Vec<Series> = Vec::new();
    for mode in ["rigid", "impostor", "mix ×1", "mix ×2"] {
        let points = r
            .rows
            .iter()
            .filter(|x| x.mode == mode)
            .filter_map(|x| Some((f64::from(x.humans), reference(x.humans)? / x.gpu_ms.filter(|&g| g > 0.0)?)))
            .collect();
        by_mode.push(Series { label: mode.into(), points });
    }
    let mut counts: Vec<u32> = r.rows.iter().map(|x| x.humans).collect();
    counts.dedup();
    let sweep = counts
        .iter()
        .map(|&n| Series {
            label: format!("{n} humans"),
            points: r
                .rows
                .iter()
                .filter(|x| x.humans == n && x.scale.is_some())
                .filter_map(|x| Some((x.gpu_ms?, x.psnr_db.min(99.0))))
                .collect(),
        })
        .collect();
    let mut samples: Vec<u32> = r.shadows.iter().map(|x| x.samples).collect();
    samples.sort_unstable();
    samples.dedup();
    let shadows = samples
        .iter()
        .map(|&k| Series {
            label: format!("{k} PCF samples"),
            points: r
                .shadows
                .iter()
                .filter(|x| x.samples == k && x.psnr_db.is_finite())
                .map(|x| (f64::from(x.size), x.psnr_db))
                .collect(),
        })
        .collect();
    vec![
        Panel {
            title: "Speed-up over all-deformable vs humans".into(),
            x_label: "humans".into(),
            log_x: true,
            series: by_mode,
        },
        Panel {
            title: "LOD sweep: PSNR dB vs GPU ms".into(),
            x_label: "GPU ms per frame".into(),
            log_x: false,
            series: sweep,
        },
        Panel {
            title: "Shadows: PSNR dB vs map size".into(),
            x_label: "shadow map side".into(),
            log_x: true,
            series: shadows,
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::report::rows::{Displayable, RenderRow, ShadowRow};

    fn row(mode: &str, humans: u32, gpu_ms: Option<f64>) -> RenderRow {
        RenderRow {
            humans,
            mode: mode.into(),
            scale: None,
            per_level: [0, 0, 0, 0, 0, humans],
            draw_calls: 1,
            gpu_ms,
            gpu_shadow_ms: None,
            gpu_main_ms: gpu_ms,
            gpu_skinning_ms: None,
            cpu_select_ms: 0.1,
            cpu_animate_ms: 0.1,
            cpu_record_ms: 0.1,
            psnr_db: f64::INFINITY,
            silhouette_iou: 1.0,
        }
    }

    #[test]
    fn missing_gpu_times_print_a_dash_not_zero() {
        let r = RenderReport {
            adapter: "test".into(),
            width: 64,
            height: 36,
            frames: 2,
            statistic: Statistic::Mean,
            rows: vec![row("deformable", 200, None), row("impostor", 200, Some(2.0))],
            shadows: vec![ShadowRow { size: 512, samples: 1, gpu_shadow_ms: None, gpu_main_ms: None, psnr_db: 30.0 }],
            displayable: vec![Displayable {
                representation: "impostor".into(),
                ms_per_human: None,
                fixed_ms: None,
                max_at_30hz: None,
                max_at_30hz_marginal: None,
                frequency_hz: None,
                mb_per_s: None,
                location: None,
            }],
            atlas: (1, 1),
            impostor_keyframes: 1,
            atlas_mb: 0.0,
            bake_seconds: 0.0,
            timestamps: false,
            skinning: vec![],
        };
        let md = render_markdown(&r);
        assert!(md.contains("**mean** of 2 timed frames"), "{md}");
        assert!(md.contains("| 200 | deformable | 0 | 0 | 200 | 1 | — | — | — | — |"), "{md}");
        assert!(md.contains("| 512² | 1 | — | — | 30.0 |"), "{md}");
        assert!(!md.contains("| 0.0 |"), "{md}");
        let json = serde_json::to_value(&r).unwrap();
        assert!(json["rows"][0]["gpu_ms"].is_null());
        assert_eq!(json["statistic"], "mean");
        // No point at 0 in the plots.
        assert!(render_panels(&r)[0].series.iter().all(|s| s.points.is_empty()));
    }
}
