//! Image comparisons for tests and the accuracy report: PSNR and silhouette IoU.

/// Peak signal-to-noise ratio of the RGB channels, dB (∞ for identical images; 0 when the
/// sizes differ — the worst, rather than a panic).
#[must_use]
pub fn psnr(a: &image::RgbaImage, b: &image::RgbaImage) -> f64 {
    if a.dimensions() != b.dimensions() || a.as_raw().is_empty() {
        return 0.0;
    }
    let (mut se, mut n) = (0.0f64, 0u64);
    for (pa, pb) in a.pixels().zip(b.pixels()) {
        for c in 0..3 {
            let d = f64::from(pa[c]) - f64::from(pb[c]);
            se += d * d;
            n += 1;
        }
    }
    let mse = se / n.max(1) as f64;
    if mse <= 0.0 { f64::INFINITY } else { 10.0 * (255.0f64 * 255.0 / mse).log10() }
}

/// Intersection over union of two masks (`true` = covered). Two empty masks give 1.
#[must_use]
pub fn iou(a: &[bool], b: &[bool]) -> f64 {
    let (mut inter, mut union) = (0u64, 0u64);
    for (&x, &y) in a.iter().zip(b) {
        inter += u64::from(x && y);
        union += u64::from(x || y);
    }
    if union == 0 { 1.0 } else { inter as f64 / union as f64 }
}

/// Pixels that differ from `background` by more than `threshold` in any channel.
#[must_use]
pub fn mask_not(img: &image::RgbaImage, background: [u8; 3], threshold: u8) -> Vec<bool> {
    img.pixels().map(|p| (0..3).any(|c| p[c].abs_diff(background[c]) > threshold)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psnr_and_iou_of_known_images() {
        let a = image::RgbaImage::from_pixel(4, 4, image::Rgba([100, 100, 100, 255]));
        let mut b = a.clone();
        assert!(psnr(&a, &b).is_infinite());
        b.put_pixel(0, 0, image::Rgba([110, 100, 100, 255]));
        // MSE = 100 / 48.
        let expected = 10.0 * (255.0f64 * 255.0 / (100.0 / 48.0)).log10();
        assert!((psnr(&a, &b) - expected).abs() < 1e-9);
        assert_eq!(iou(&[true, true, false, false], &[true, false, true, false]), 1.0 / 3.0);
        assert_eq!(iou(&[false], &[false]), 1.0);
        assert_eq!(mask_not(&b, [100, 100, 100], 5).iter().filter(|&&m| m).count(), 1);
    }
}
