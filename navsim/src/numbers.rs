//! Points and poses as the tools take them on their command lines: N comma-separated finite
//! numbers ("X,Y" for a point, "X,Y,THETA" for a pose), for clap's `value_parser`.

/// Parses `text` as N comma-separated finite numbers; the error says what was wrong.
pub fn parse_numbers<const N: usize>(text: &str) -> Result<[f64; N], String> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>().map_err(|e| format!("{v:?}: {e}")))
        .collect::<Result<_, _>>()?;
    let values: [f64; N] =
        values.try_into().map_err(|v: Vec<f64>| format!("{N} comma-separated numbers, not {}", v.len()))?;
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => Err(format!("{v} is not a finite number")),
        None => Ok(values),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn takes_exactly_n_finite_numbers() {
        assert_eq!(parse_numbers::<3>(" 1.5, -2,0.25"), Ok([1.5, -2.0, 0.25]));
        assert_eq!(parse_numbers::<2>("1,2,3"), Err("2 comma-separated numbers, not 3".into()));
        assert_eq!(parse_numbers::<2>("1,inf"), Err("inf is not a finite number".into()));
        assert_eq!(parse_numbers::<2>("NaN,1"), Err("NaN is not a finite number".into()));
        assert!(parse_numbers::<2>("1,x").unwrap_err().starts_with("\"x\""));
    }
}
