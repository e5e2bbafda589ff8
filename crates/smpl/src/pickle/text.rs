//! The text forms of protocol 0: Python string literals (`STRING`), raw-unicode-escape
//! (`UNICODE`), and decimal ints, longs and floats.

use super::value::Value;

/// `STRING`'s argument: a quoted Python 2 byte-string literal with backslash escapes.
pub(super) fn string_literal(line: &[u8]) -> Result<Vec<u8>, String> {
    let body = match line {
        [q @ (b'\'' | b'"'), body @ .., last] if last == q => body,
        _ => return Err("STRING argument is not a quoted literal".into()),
    };
    let mut out = Vec::with_capacity(body.len());
    let mut i = 0;
    while i < body.len() {
        let c = body[i];
        i += 1;
        if c != b'\\' {
            out.push(c);
            continue;
        }
        let Some(&e) = body.get(i) else {
            return Err("STRING literal ends in a backslash".into());
        };
        i += 1;
        match e {
            b'\n' => {}
            b'\\' | b'\'' | b'"' => out.push(e),
            b'a' => out.push(7),
            b'b' => out.push(8),
            b'f' => out.push(12),
            b'n' => out.push(b'\n'),
            b'r' => out.push(b'\r'),
            b't' => out.push(b'\t'),
            b'v' => out.push(11),
            b'x' => {
                let hex = body
                    .get(i..i + 2)
                    .and_then(|h| std::str::from_utf8(h).ok())
                    .and_then(|h| u8::from_str_radix(h, 16).ok())
                    .ok_or("invalid \\x escape in STRING literal")?;
                out.push(hex);
                i += 2;
            }
            b'0'..=b'7' => {
                let mut v = u32::from(e - b'0');
                for _ in 0..2 {
                    match body.get(i) {
                        Some(&d @ b'0'..=b'7') => {
                            v = v * 8 + u32::from(d - b'0');
                            i += 1;
                        }
                        _ => break,
                    }
                }
                out.push(v as u8);
            }
            other => out.extend([b'\\', other]),
        }
    }
    Ok(out)
}

/// `UNICODE`'s argument: latin-1 bytes in which (an odd run of backslashes followed by) `\u`
/// and `\U` escape code points, as Python's `raw-unicode-escape` codec reads it.
pub(super) fn raw_unicode_escape(line: &[u8]) -> Result<String, String> {
    let mut out = String::with_capacity(line.len());
    let mut high: Option<u32> = None;
    let mut i = 0;
    let mut backslashes = 0;
    while i < line.len() {
        let c = line[i];
        let escape = match (backslashes % 2, line.get(i + 1)) {
            (_, _) if c != b'\\' => None,
            (0, Some(b'u')) => Some(4),
            (0, Some(b'U')) => Some(8),
            _ => None,
        };
        let Some(digits) = escape else {
            backslashes = if c == b'\\' { backslashes + 1 } else { 0 };
            push_code_point(&mut out, &mut high, u32::from(c))?;
            i += 1;
            continue;
        };
        let cp = line
            .get(i + 2..i + 2 + digits)
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u32::from_str_radix(h, 16).ok())
            .ok_or("truncated \\u escape in UNICODE")?;
        push_code_point(&mut out, &mut high, cp)?;
        backslashes = 0;
        i += 2 + digits;
    }
    match high {
        Some(_) => Err("lone surrogate in UNICODE".into()),
        None => Ok(out),
    }
}

/// Appends a code point, joining UTF-16 surrogate pairs (which Python keeps as two).
fn push_code_point(out: &mut String, high: &mut Option<u32>, cp: u32) -> Result<(), String> {
    let cp = match (high.take(), cp) {
        (None, 0xD800..=0xDBFF) => {
            *high = Some(cp);
            return Ok(());
        }
        (Some(h), 0xDC00..=0xDFFF) => 0x10000 + ((h - 0xD800) << 10) + (cp - 0xDC00),
        (Some(_), _) | (None, 0xDC00..=0xDFFF) => return Err("lone surrogate in UNICODE".into()),
        (None, cp) => cp,
    };
    out.push(char::from_u32(cp).ok_or("invalid code point in UNICODE")?);
    Ok(())
}

/// `INT`'s argument: a decimal int, or `01`/`00` for Python 2's True/False.
pub(super) fn int(line: &str) -> Result<Value, String> {
    match line {
        "01" => Ok(Value::Bool(true)),
        "00" => Ok(Value::Bool(false)),
        _ => long(line),
    }
}

/// `LONG`'s argument: a decimal int with an optional trailing `L`.
pub(super) fn long(line: &str) -> Result<Value, String> {
    line.strip_suffix('L')
        .unwrap_or(line)
        .parse::<i128>()
        .map(Value::Int)
        .map_err(|_| format!("`{line}` is not an int of at most 128 bits"))
}

/// `FLOAT`'s argument: Python's `repr` of a float (`inf`, `nan` included).
pub(super) fn float(line: &str) -> Result<Value, String> {
    line.parse::<f64>()
        .map(Value::Float)
        .map_err(|_| format!("`{line}` is not a float"))
}
