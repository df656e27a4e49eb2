//! The mutations: a seeded generator (splitmix64, so a case is reproduced
//! from its seed alone) and edits of bytes, lengths and numbers. Numbers are
//! edited both as text (headers: `DimSize = 4 4 4`) and as little- and
//! big-endian binary fields (NIfTI's header), replaced by values that sit on
//! the edges loaders must handle.

/// Cases draw from the project's one seeded generator.
pub use crate::rng::SplitMix64 as Rng;

/// Numbers that sit on the edges of what a header may say.
const TEXT_NUMBERS: [&str; 18] = [
    "0",
    "-1",
    "1",
    "2",
    "-2",
    "255",
    "65536",
    "2147483647",
    "4294967296",
    "-2147483648",
    "16385",
    "99999999999999999999",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "0.0000001",
    "3.5",
];

const BINARY_NUMBERS: [i64; 12] =
    [0, -1, 1, 2, 348, 352, 0x7fff, -0x8000, 0xffff, 0x7fff_ffff, -0x8000_0000, 0x0001_0000];

/// One mutation of `data`, chosen by `rng`.
pub fn mutate(rng: &mut Rng, data: &mut Vec<u8>) {
    if data.is_empty() {
        data.push(rng.next_u64() as u8);
        return;
    }
    match rng.below(10) {
        0 => {
            let at = rng.below(data.len());
            data[at] ^= 1 << rng.below(8);
        }
        1 => {
            let at = rng.below(data.len());
            data[at] = rng.next_u64() as u8;
        }
        2 => {
            let at = rng.below(data.len() + 1);
            let n = 1 + rng.below(16);
            let bytes: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
            data.splice(at..at, bytes);
        }
        3 => {
            let at = rng.below(data.len());
            let n = (1 + rng.below(64)).min(data.len() - at);
            data.drain(at..at + n);
        }
        4 => {
            let keep = rng.below(data.len());
            data.truncate(keep);
        }
        5 => {
            // Repeat a chunk: lengths and counts that no longer match.
            let at = rng.below(data.len());
            let n = (1 + rng.below(256)).min(data.len() - at);
            let chunk = data[at..at + n].to_vec();
            let to = rng.below(data.len() + 1);
            data.splice(to..to, chunk);
        }
        6 | 7 => replace_text_number(rng, data),
        _ => replace_binary_number(rng, data),
    }
}

/// Replaces one run of ASCII digits (with its sign and fraction) by an edge value.
fn replace_text_number(rng: &mut Rng, data: &mut Vec<u8>) {
    let starts: Vec<usize> =
        (0..data.len()).filter(|&i| data[i].is_ascii_digit() && (i == 0 || !data[i - 1].is_ascii_digit())).collect();
    if starts.is_empty() {
        return replace_binary_number(rng, data);
    }
    let mut start = *rng.pick(&starts);
    if start > 0 && data[start - 1] == b'-' {
        start -= 1;
    }
    let mut end = start + 1;
    while end < data.len() && (data[end].is_ascii_digit() || data[end] == b'.' || data[end] == b'e') {
        end += 1;
    }
    let with = rng.pick(&TEXT_NUMBERS).as_bytes().to_vec();
    data.splice(start..end, with);
}

/// Overwrites a 2- or 4-byte field at a random (2-aligned) offset.
fn replace_binary_number(rng: &mut Rng, data: &mut [u8]) {
    let width = if rng.below(2) == 0 { 2 } else { 4 };
    if data.len() < width {
        return;
    }
    let at = rng.below(data.len() - width + 1) & !1;
    let v = *rng.pick(&BINARY_NUMBERS);
    let (le, be) = (v.to_le_bytes(), v.to_be_bytes());
    let field = if rng.below(2) == 0 { &le[..width] } else { &be[8 - width..] };
    data[at..at + width].copy_from_slice(field);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_seed_gives_the_same_mutations() {
        let run = |seed| {
            let mut rng = Rng::new(seed);
            let mut d = b"DimSize = 4 4 4\nElementType = MET_UCHAR\n".to_vec();
            for _ in 0..50 {
                mutate(&mut rng, &mut d);
            }
            d
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    #[test]
    fn text_numbers_are_replaced_whole() {
        let mut rng = Rng::new(1);
        let mut d = b"sizes: 123 -45 6.5".to_vec();
        replace_text_number(&mut rng, &mut d);
        let s = String::from_utf8(d).unwrap();
        let words: Vec<&str> = s.trim_start_matches("sizes: ").split(' ').collect();
        assert_eq!(words.len(), 3, "{s}");
        assert!(words.iter().filter(|w| TEXT_NUMBERS.contains(w)).count() >= 1, "{s}");
    }
}
