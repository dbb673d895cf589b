//! CRC-8/SMBUS: polynomial 0x07, initial value 0, no reflection, no final xor.
//!
//! A table makes the host decoder fast; the gateware derives its byte-wise update (eight
//! parities) from the same [`TABLE`], so both compute one function by construction.

/// The generator polynomial (x^8 + x^2 + x + 1, without the x^8 term).
pub const POLY: u8 = 0x07;

const fn make_table() -> [u8; 256] {
    let mut table = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u8;
        let mut b = 0;
        while b < 8 {
            c = if c & 0x80 != 0 { (c << 1) ^ POLY } else { c << 1 };
            b += 1;
        }
        table[i] = c;
        i += 1;
    }
    table
}

/// The CRC of each single byte from a zero register: `update(crc, byte) == TABLE[crc ^ byte]`.
/// The table is linear over GF(2), which is how the gateware's framer turns it into logic.
pub const TABLE: [u8; 256] = make_table();

/// The table the functions index: one copy in memory.
static LOOKUP: [u8; 256] = TABLE;

/// Folds one more byte into a running CRC.
#[inline]
pub fn update(crc: u8, byte: u8) -> u8 {
    LOOKUP[(crc ^ byte) as usize]
}

/// CRC-8/SMBUS of `data`.
pub fn crc8(data: &[u8]) -> u8 {
    data.iter().fold(0, |c, &b| update(c, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_value() {
        assert_eq!(crc8(b"123456789"), 0xF4);
        assert_eq!(crc8(&[]), 0);
    }

    #[test]
    fn table_matches_bitwise_definition() {
        fn bitwise(data: &[u8]) -> u8 {
            let mut c = 0u8;
            for &b in data {
                c ^= b;
                for _ in 0..8 {
                    c = if c & 0x80 != 0 { (c << 1) ^ 0x07 } else { c << 1 };
                }
            }
            c
        }
        let data: Vec<u8> = (0..=255u8).collect();
        for n in 0..data.len() {
            assert_eq!(crc8(&data[..n]), bitwise(&data[..n]));
        }
    }
}
