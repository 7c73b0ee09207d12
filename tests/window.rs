//! The window under Xvfb (CI installs `xvfb`): it opens, walks the street, writes its
//! screenshot, follows a script to its end and exits cleanly; settings persist; without a
//! display it says so in one line. These tests fail — never skip — without `xvfb-run`.
#![cfg(feature = "window")]

use std::path::Path;
use std::process::Command;

fn assets_db() -> std::path::PathBuf {
    // Shared with tests/render.rs (built there first when both run).
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("render-tests-assets.db")
}

/// `crowdpatch` in a `width` × `height` window under a fresh Xvfb display, with the shared
/// asset database.
fn in_xvfb(width: u32, height: u32) -> Command {
    in_xvfb_running(&[], width, height)
}

/// `crowdpatch COMMAND…` (e.g. `city --map F`) in a window as [`in_xvfb`]: the window's
/// flags follow the command that opens it.
fn in_xvfb_running(command: &[&str], width: u32, height: u32) -> Command {
    let mut c = Command::new("xvfb-run");
    c.args(["-a", "-s", &format!("-screen 0 {width}x{height}x24")])
        .arg(env!("CARGO_BIN_EXE_crowdpatch"))
        .args(command)
        .args(["--width", &width.to_string(), "--height", &height.to_string()])
        .arg("--assets")
        .arg(assets_db())
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .env("XDG_CACHE_HOME", fresh_cache_folder());
    c
}

/// An empty user cache folder for one window run (the street's patches persist there by
/// default), so that every run starts cold.
fn fresh_cache_folder() -> std::path::PathBuf {
    static RUNS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("window-cache-{n}"));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The "last frame: N humans drawn" the window prints at exit.
fn humans_drawn(stdout: &str) -> u32 {
    stdout
        .split("last frame: ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no humans-drawn count in {stdout}"))
}

#[test]
fn the_window_walks_the_street_screenshots_follows_a_script_and_exits_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("shot.png");
    let settings = dir.path().join("viewer.ron");
    // Settings from an earlier run: shadows off, a shorter view.
    std::fs::write(&settings, "(effects: (shadows: (enabled: false)), view_distance: 96.0)").unwrap();
    let script = dir.path().join("fly.ron");
    std::fs::write(
        &script,
        "(keys: [(t: 0.0, eye: (0.0, 6.0, -16.0), target: (30.0, 0.0, -14.0)), \
          (t: 0.25, eye: (2.0, 6.0, -16.0), target: (32.0, 0.0, -14.0))], fixed_step: Some(0.05))",
    )
    .unwrap();
    let out = in_xvfb(640, 360)
        .args(["--screenshot-after", "3", "--lod-debug-colours"])
        .arg("--screenshot")
        .arg(&shot)
        .arg("--settings")
        .arg(&settings)
        .arg("--script")
        .arg(&script)
        .output()
        .expect("xvfb-run must be installed (scripts/test.sh installs xvfb)");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}\nstdout: {stdout}\nstderr: {stderr}", out.status);
    // The script (0.25 s at 0.05 s a frame) ended the run by itself.
    let frames: u32 = stdout.split_whitespace().next().and_then(|w| w.parse().ok()).expect("frame count");
    assert!((5..=7).contains(&frames), "{frames} frames\n{stdout}");
    assert!(stdout.contains(" 0 shadow draws"), "the saved settings (shadows off) were used:\n{stdout}");
    let drawn = humans_drawn(&stdout);
    assert!(drawn > 50, "{drawn} humans drawn\n{stdout}");

    let img = image::open(&shot).expect("the screenshot is a PNG").to_rgba8();
    assert_eq!(img.dimensions(), (640, 360));
    // The crowd is in it: the debug colouring paints rigid humans red and deformable ones
    // blue, colours nothing else in the street has.
    let red = img.pixels().filter(|p| p.0[0] as i32 > p.0[1] as i32 + 70 && p.0[0] as i32 > p.0[2] as i32 + 70).count();
    let blue =
        img.pixels().filter(|p| p.0[2] as i32 > p.0[0] as i32 + 70 && p.0[2] as i32 > p.0[1] as i32 + 40).count();
    assert!(red > 40 && blue > 40, "red (rigid) {red} px, blue (deformable) {blue} px");
    let distinct: std::collections::HashSet<[u8; 4]> = img.pixels().map(|p| p.0).collect();
    assert!(distinct.len() > 500, "{} colours: not a blank frame", distinct.len());

    // The settings were written back, whole, and still say what they said.
    let text = std::fs::read_to_string(&settings).unwrap();
    assert!(text.contains("view_distance: 96.0"), "{text}");
    let dir = settings.parent().unwrap();
    let temporaries = std::fs::read_dir(dir)
        .unwrap()
        .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().ends_with(".tmp~"));
    assert_eq!(temporaries.count(), 0, "no temporary file is left beside the settings");
}

/// `--mix` names templates of the asset database; an unknown name is refused before the
/// window opens, in one line that lists the templates there are, exit 2.
#[test]
fn a_template_mix_naming_no_template_is_refused_in_one_line() {
    let out = in_xvfb(320, 200).args(["--mix", "man=2,robot=1", "--no-settings"]).output().expect("xvfb-run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--mix: no human template is called `robot`; there are: man, woman, child"), "{stderr}");
    assert_eq!(stderr.lines().filter(|l| l.starts_with("error")).count(), 1, "{stderr}");
}

#[test]
fn without_a_display_the_window_says_so_in_one_line() {
    let out = Command::new(env!("CARGO_BIN_EXE_crowdpatch"))
        .args(["--no-settings"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("no display") && stderr.contains("--headless"), "{stderr}");
}

/// What share of a screenshot is sky (the clear colour's blue), buildings (the warm façade
/// and roof colours: red well above blue) and ground (the neutral greys of pavement, road
/// and square). People and trees are small or fall in none of the three.
fn picture_shares(img: &image::RgbaImage) -> (f64, f64, f64) {
    let n = f64::from(img.width() * img.height()).max(1.0);
    let (mut sky, mut building, mut ground) = (0u32, 0u32, 0u32);
    for p in img.pixels() {
        let [r, g, b, _] = p.0.map(i32::from);
        if b > r + 25 && b > g + 5 {
            sky += 1;
        } else if r > b + 30 && r >= g {
            building += 1;
        } else if (r - b).abs() <= 20 && (r - g).abs() <= 20 && (g - b).abs() <= 20 {
            ground += 1;
        }
    }
    (f64::from(sky) / n, f64::from(building) / n, f64::from(ground) / n)
}

/// `city --map` on the district fixture (lon/lat footprints turned off the axes, courtyards,
/// heights from `building:levels` and `height`): the first screenshot shows the ground, the
/// extruded buildings and at least 100 people, not the sky. The same view with objects and
/// people off (nothing but ground) has no building pixels: the picture's building share comes
/// from buildings, not from clothes or the ground's texture.
#[test]
fn a_city_from_a_map_opens_on_its_streets_with_ground_buildings_and_people_in_sight() {
    let dir = tempfile::tempdir().unwrap();
    let map = concat!(env!("CARGO_MANIFEST_DIR"), "/maps/district.geojson");
    let shoot = |name: &str, effects: Option<&str>| {
        let shot = dir.path().join(format!("{name}.png"));
        let mut c = in_xvfb_running(&["city", "--map", map], 640, 360);
        c.arg("--no-settings").args(["--screenshot-after", "2", "--exit", "--screenshot"]).arg(&shot);
        if let Some(text) = effects {
            let path = dir.path().join(format!("{name}.ron"));
            std::fs::write(&path, text).unwrap();
            c.arg("--effects").arg(path);
        }
        let out = c.output().expect("xvfb-run must be installed (scripts/test.sh installs xvfb)");
        let stdout = String::from_utf8_lossy(&out.stdout).to_string();
        assert!(out.status.success(), "stdout: {stdout}\nstderr: {}", String::from_utf8_lossy(&out.stderr));
        (image::open(&shot).expect("a PNG").to_rgba8(), stdout)
    };
    let (img, stdout) = shoot("city", None);
    assert!(stdout.contains("cells") && stdout.contains("buildings"), "{stdout}");
    let drawn = humans_drawn(&stdout);
    assert!(drawn >= 100, "{drawn} humans drawn in the city's first view\n{stdout}");
    let (sky, building, ground) = picture_shares(&img);
    let shares = format!("sky {sky:.3}, buildings {building:.3}, ground {ground:.3}");
    assert!(sky < 0.35, "the first view is mostly sky: {shares}");
    assert!(building > 0.04, "no buildings in sight: {shares}");
    assert!(ground > 0.2, "no ground in sight: {shares}");

    let (bare, _) = shoot("bare", Some("(objects: false, tiers: (deformable: false, rigid: false, impostor: false))"));
    let (_, bare_building, bare_ground) = picture_shares(&bare);
    assert!(bare_building < 0.01, "building pixels without buildings: {bare_building:.3} (with: {building:.3})");
    assert!(bare_ground > ground, "the ground the buildings hid shows: {bare_ground:.3} vs {ground:.3}");
}

#[test]
fn a_broken_settings_file_is_reported_with_its_line_and_left_as_it_is() {
    let dir = tempfile::tempdir().unwrap();
    let settings = dir.path().join("viewer.ron");
    let broken = "(view_distance: 96.0,\n  density: oops)";
    std::fs::write(&settings, broken).unwrap();
    let out = in_xvfb(320, 180)
        .args(["--screenshot-after", "1", "--exit"])
        .arg("--screenshot")
        .arg(dir.path().join("s.png"))
        .arg("--settings")
        .arg(&settings)
        .output()
        .expect("xvfb-run must be installed (scripts/test.sh installs xvfb)");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("viewer.ron:2:") && stderr.contains("leaving the file as it is"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&settings).unwrap(), broken, "the broken file was not overwritten");
}

/// The first view a newcomer gets (`crowdpatch` with no settings: auto-walk at eye height,
/// 60 frames) is the street, not the back of a walker: the auto-walk camera keeps `CLEAR`
/// from the walkers ahead (tested on its own in `app::camera`), so no human covers more than
/// a tenth of the screenshot. A human is a connected patch of the debug colouring's blue (the
/// deformable humans, the near ones; a colour nothing else has); humans overlapping on screen
/// count as one, so the check is, if anything, stricter.
#[test]
fn the_first_view_is_the_street_not_the_back_of_a_walker() {
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("first.png");
    let out = in_xvfb(640, 360)
        .args(["--no-settings", "--screenshot-after", "60", "--exit", "--lod-debug-colours", "--screenshot"])
        .arg(&shot)
        .output()
        .expect("xvfb-run must be installed (scripts/test.sh installs xvfb)");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(humans_drawn(&stdout) > 50, "{stdout}");
    let img = image::open(&shot).expect("the screenshot is a PNG").to_rgba8();
    let (w, h) = (img.width() as usize, img.height() as usize);
    let blue: Vec<bool> =
        img.pixels().map(|p| p.0[2] as i32 > p.0[0] as i32 + 70 && p.0[2] as i32 > p.0[1] as i32 + 40).collect();
    // The largest 4-connected patch of blue.
    let (mut seen, mut largest) = (vec![false; w * h], 0usize);
    for start in 0..w * h {
        if !blue[start] || seen[start] {
            continue;
        }
        let (mut stack, mut size) = (vec![start], 0usize);
        seen[start] = true;
        while let Some(i) = stack.pop() {
            size += 1;
            let (x, y) = (i % w, i / w);
            let near = [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (y + 1 < h).then(|| i + w),
            ];
            for j in near.into_iter().flatten() {
                if blue[j] && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        largest = largest.max(size);
    }
    let share = largest as f64 / (w * h) as f64;
    assert!(share <= 0.1, "one human covers {:.1} % of the first view", share * 100.0);
}

/// A second start reads what the first wrote: the street's patches from the user's cache
/// folder, the impostor atlases from the folder beside the asset database (`… read from …`),
/// and says how long its first frame took. (The times are printed, not asserted: the
/// benchmarks `world/first_view` and `warm_start` measure them.)
#[test]
fn a_second_start_reads_the_patches_and_the_impostor_atlases_the_first_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("xdg-cache");
    let start = |n: u32| {
        let out = in_xvfb(320, 180)
            .args(["--no-settings", "--screenshot-after", "1", "--exit", "--screenshot"])
            .arg(dir.path().join(format!("start{n}.png")))
            .env("XDG_CACHE_HOME", &cache)
            .output()
            .expect("xvfb-run must be installed (scripts/test.sh installs xvfb)");
        let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(out.status.success(), "start {n}: {stdout}\n{stderr}");
        let first = stdout.lines().find(|l| l.starts_with("first frame ")).unwrap_or_else(|| panic!("{stdout}"));
        eprintln!("start {n}: {first}");
        (first.to_owned(), stderr.into_owned())
    };
    let (_, stderr) = start(1);
    assert!(stderr.contains(": new"), "the first start creates the patch cache: {stderr}");
    let (first, stderr) = start(2);
    assert!(first.contains("impostor atlases") && first.contains("(read from "), "{first}");
    let reused = stderr.lines().find(|l| l.starts_with("patch cache ")).unwrap_or_else(|| panic!("{stderr}"));
    let patches: u64 = reused.rsplit(": ").next().and_then(|s| s.split_whitespace().next()?.parse().ok()).unwrap_or(0);
    assert!(patches > 10, "the second start reads the patches the first wrote: {reused}");
}
