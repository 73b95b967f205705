//! Decimal numbers of MOTChallenge text files, parsed exactly as [`str::parse::<f64>`] does but
//! faster for the common short forms (`123`, `-4.5`, `0.86`): with at most 15 significant
//! digits the mantissa `m` and `10^k` are both exact in `f64`, so `m / 10^k` is the correctly
//! rounded value (Clinger's fast path). Everything else (exponents, `inf`, long mantissas)
//! goes to the standard library.

/// `10^k` for `k = 0..=15`, each exact in `f64`.
const POW10: [f64; 16] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
];

/// `[+-]digits[.digits]` with at most 15 digits, or `None` for any other form.
fn fast(field: &str) -> Option<f64> {
    let bytes = field.as_bytes();
    let (negative, body) = match bytes.first()? {
        b'-' => (true, &bytes[1..]),
        b'+' => (false, &bytes[1..]),
        _ => (false, bytes),
    };
    let (mut mantissa, mut digits, mut fraction) = (0u64, 0usize, None::<usize>);
    for &c in body {
        match c {
            b'0'..=b'9' => {
                mantissa = mantissa * 10 + u64::from(c - b'0');
                digits += 1;
                if let Some(f) = &mut fraction {
                    *f += 1;
                }
                if digits > 15 {
                    return None;
                }
            }
            b'.' if fraction.is_none() => fraction = Some(0),
            _ => return None,
        }
    }
    if digits == 0 {
        return None;
    }
    let value = mantissa as f64 / POW10[fraction.unwrap_or(0)];
    Some(if negative { -value } else { value })
}

/// Parses a comma-separated line of short decimals in one pass over its bytes (spaces around
/// fields allowed), the layout of nearly every MOTChallenge file; `false` (with `out` in any
/// state) when any field has another form, for the caller to take the general path.
pub(crate) fn parse_csv_line(line: &str, out: &mut Vec<f64>) -> bool {
    out.clear();
    let bytes = line.as_bytes();
    let (n, mut i) = (bytes.len(), 0);
    loop {
        while i < n && bytes[i] == b' ' {
            i += 1;
        }
        let negative = i < n && bytes[i] == b'-';
        if i < n && (bytes[i] == b'-' || bytes[i] == b'+') {
            i += 1;
        }
        let first = i;
        let mut mantissa = 0u64;
        while i < n && bytes[i].is_ascii_digit() {
            mantissa = mantissa.wrapping_mul(10) + u64::from(bytes[i] - b'0');
            i += 1;
        }
        let mut digits = i - first;
        let mut fraction = 0;
        if i < n && bytes[i] == b'.' {
            i += 1;
            let start = i;
            while i < n && bytes[i].is_ascii_digit() {
                mantissa = mantissa.wrapping_mul(10) + u64::from(bytes[i] - b'0');
                i += 1;
            }
            fraction = i - start;
            digits += fraction;
        }
        if digits == 0 || digits > 15 {
            return false;
        }
        let value = mantissa as f64 / POW10[fraction];
        out.push(if negative { -value } else { value });
        while i < n && bytes[i] == b' ' {
            i += 1;
        }
        if i == n {
            return true;
        }
        if bytes[i] != b',' {
            return false;
        }
        i += 1;
    }
}

/// Parses one field; `None` when it is not a number.
pub(crate) fn parse_f64(field: &str) -> Option<f64> {
    fast(field).or_else(|| field.parse().ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equals_the_standard_parser_bit_for_bit() {
        let fixed = [
            "0",
            "-0",
            "+7",
            "1.",
            ".5",
            "-.25",
            "0.86",
            "1234.567",
            "999999999999999",
            "0.000000000000001",
            "123456789.123456",
            "1234567890123456",
            "1e3",
            "-2.5E-3",
            "inf",
            "NaN",
            "",
            "-",
            ".",
            "1.2.3",
            "12a",
            " 1",
        ];
        // Seeded pseudo-random decimals with up to 17 digits and any dot position.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut cases: Vec<String> = fixed.iter().map(|s| s.to_string()).collect();
        for _ in 0..20_000 {
            let len = 1 + (next() % 17) as usize;
            let mut s: String = (0..len)
                .map(|_| char::from(b'0' + (next() % 10) as u8))
                .collect();
            let dot = (next() % (len as u64 + 2)) as usize;
            if dot <= len {
                s.insert(dot, '.');
            }
            if next() % 3 == 0 {
                s.insert(0, '-');
            }
            cases.push(s);
        }
        for s in &cases {
            let std = s.parse::<f64>().ok();
            let ours = parse_f64(s);
            assert_eq!(ours.map(f64::to_bits), std.map(f64::to_bits), "{s:?}");
        }
        // Whole lines: the one-pass parser gives the same values, or declines.
        let mut out = Vec::new();
        for w in cases.chunks(3) {
            let line = w.join(" , ");
            let want: Option<Vec<u64>> = w
                .iter()
                .map(|f| f.trim().parse::<f64>().ok().map(f64::to_bits))
                .collect();
            if parse_csv_line(&line, &mut out) {
                let got: Vec<u64> = out.iter().map(|v| v.to_bits()).collect();
                assert_eq!(Some(got), want, "{line:?}");
            }
        }
        assert!(parse_csv_line("1,2, 3.5 ,-4", &mut out));
        assert_eq!(out, [1.0, 2.0, 3.5, -4.0]);
        assert!(!parse_csv_line("1,,2", &mut out) && !parse_csv_line("1,2e3", &mut out));
    }
}
