//! Number formatting shared by reports, criteria and goldens.

/// 4 significant digits, plain notation for 1e-3 ≤ |x| < 1e6.
pub fn sig4(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    // Round first so that 9.9996 → 10.00 picks the right exponent.
    let e0 = x.abs().log10().floor() as i32;
    let scale = 10f64.powi(3 - e0);
    let r = (x * scale).round() / scale;
    let e = r.abs().log10().floor() as i32;
    if (-3..6).contains(&e) {
        let decimals = (3 - e).max(0) as usize;
        let s = format!("{r:.decimals$}");
        let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
        if s == "-0" {
            "0".into()
        } else {
            s
        }
    } else {
        format!("{r:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_significant_digits() {
        assert_eq!(sig4(51.2345), "51.23");
        assert_eq!(sig4(-0.000123456), "-1.235e-4");
        assert_eq!(sig4(0.0012345), "0.001235");
        assert_eq!(sig4(9.99996), "10");
        assert_eq!(sig4(123456.0), "123500");
        assert_eq!(sig4(1.5e7), "1.500e7");
        assert_eq!(sig4(0.7), "0.7");
        assert_eq!(sig4(-0.0), "0");
    }
}
