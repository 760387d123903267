//! The weights-blob parser on arbitrary bytes, and on arbitrary bytes with a
//! valid checksum patched in (the fuzzer cannot guess a CRC-32, and without
//! this only the header checks would ever be reached).
//!
//! Beyond "no panic": a blob that parses re-serialises to the same bytes;
//! `parse` accepts only blobs of exactly `BLOB_LEN` bytes; its error is the
//! one the header calls for; the parsed net classifies every input without
//! overflow, and the float round trip is exact and finite.
#![no_main]

use goji_core::Error;
use goji_core::error::WeightsError;
use goji_core::net::classify;
use goji_core::weights::{self, INPUTS, MAGIC, VERSION, Weights, crc32};
use libfuzzer_sys::fuzz_target;

const CRC_OFFSET: usize = Weights::BLOB_LEN - 4;

fn check(blob: &[u8]) {
    let parsed = Weights::parse(blob);
    match &parsed {
        Ok(w) => {
            assert_eq!(blob.len(), Weights::BLOB_LEN);
            // A version-2 blob with input mode 0 is a raw net, which is written as version 1.
            let mut want = blob.to_vec();
            if want[4..6] == [2, 0] && want[14] == 0 {
                want[4] = 1;
                let crc = crc32(&want[..CRC_OFFSET]);
                want[CRC_OFFSET..].copy_from_slice(&crc.to_le_bytes());
            }
            assert_eq!(&w.to_blob()[..], &want[..], "parse then write changed the bytes");
            let mut out = [0u8; Weights::BLOB_LEN + 3];
            assert_eq!(w.write(&mut out), Ok(Weights::BLOB_LEN));
            assert_eq!(&out[..Weights::BLOB_LEN], &want[..]);
            assert_eq!(w.input_mode().byte(), want[14]);
            assert_eq!(w.normalises_exposure(), want[14] != 0);
            assert!(w.write(&mut out[..Weights::BLOB_LEN - 1]).is_err());
            let f = w.to_float();
            assert!(f.w1.iter().flatten().chain(&f.b1).chain(&f.w2).all(|v| v.is_finite()));
            let _ = w.error_bound();
            // The fixed-point net on a few inputs taken from the blob itself.
            for chunk in blob.chunks_exact(INPUTS).take(8) {
                let mut x = [0u8; INPUTS];
                x.copy_from_slice(chunk);
                let _ = classify(w, &x);
            }
            let _ = classify(w, &[0; INPUTS]);
            let _ = classify(w, &[255; INPUTS]);
        }
        Err(Error::Weights(e)) => {
            let _ = e.to_string();
            let _ = Error::Weights(*e).to_string();
            // The first check that fails is the one reported.
            let expected_first = if blob.len() < 16 {
                Some(WeightsError::Truncated {
                    needed: 16,
                    got: blob.len(),
                })
            } else if blob[..4] != MAGIC {
                Some(WeightsError::BadMagic)
            } else if !(1..=VERSION).contains(&u16::from_le_bytes([blob[4], blob[5]])) {
                Some(WeightsError::UnsupportedVersion(u16::from_le_bytes([
                    blob[4], blob[5],
                ])))
            } else if blob[6..12] != [27, 0, 27, 0, 1, 0] {
                Some(WeightsError::BadShape)
            } else if blob.len() < Weights::BLOB_LEN {
                Some(WeightsError::Truncated {
                    needed: Weights::BLOB_LEN,
                    got: blob.len(),
                })
            } else if blob.len() > Weights::BLOB_LEN {
                Some(WeightsError::TrailingBytes)
            } else {
                None
            };
            if let Some(x) = expected_first {
                assert_eq!(*e, x);
            }
        }
        Err(e) => panic!("parse gave a non-weights error {e:?}"),
    }
}

fuzz_target!(|data: &[u8]| {
    check(data);
    // A well-formed header and checksum around the fuzzer's payload, with the
    // first byte choosing which header fields to keep from the input.
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let mut blob = weights::builtin().to_blob().to_vec();
    for (d, &s) in blob.iter_mut().skip(12).zip(rest) {
        *d = s;
    }
    if mode & 1 != 0 {
        blob[12] %= 24;
        blob[13] %= 20;
    }
    if mode & 2 == 0 {
        blob[14] = 0;
        blob[15] = 0;
    }
    let crc = crc32(&blob[..CRC_OFFSET]);
    blob[CRC_OFFSET..].copy_from_slice(&crc.to_le_bytes());
    check(&blob);
    if mode & 4 != 0 {
        // Same blob, one byte short or one too long.
        check(&blob[..Weights::BLOB_LEN - 1]);
        blob.push(mode);
        check(&blob);
    }
});
