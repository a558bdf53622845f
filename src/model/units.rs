//! How numbers are printed in messages: short, whatever their size.

/// A number as messages print it: at most six significant digits, with an exponent outside
/// 1e-4 ≤ |v| < 1e6 (Rust's `{}` had printed `max_overlap = 1e-320` with 320 digits).
pub fn short(v: f64) -> String {
    let trim = |s: &str| match s.contains('.') {
        true => s.trim_end_matches('0').trim_end_matches('.').to_owned(),
        false => s.to_owned(),
    };
    let a = v.abs();
    if !v.is_finite() || v == 0.0 {
        format!("{v}")
    } else if (1e-4..1e6).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        trim(&format!("{v:.decimals$}"))
    } else {
        let s = format!("{v:.5e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{}e{exponent}", trim(mantissa))
    }
}

/// `text` with every number of more than 12 characters printed [`short`] (the TOML parser's own
/// messages print a value like 1e-320 with all its digits).
pub fn short_numbers(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut number = String::new();
    let flush = |number: &mut String, out: &mut String| {
        match number.parse::<f64>() {
            Ok(v) if number.len() > 12 => out.push_str(&short(v)),
            _ => out.push_str(number),
        }
        number.clear();
    };
    for c in text.chars() {
        let continues = c.is_ascii_digit()
            || (!number.is_empty() && (c == '.' || c == 'e' || c == 'E'))
            || ((c == '-' || c == '+') && number.ends_with(['e', 'E']));
        if continues {
            number.push(c);
        } else {
            flush(&mut number, &mut out);
            out.push(c);
        }
    }
    flush(&mut number, &mut out);
    out
}
