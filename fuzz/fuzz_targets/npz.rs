//! `bodykit_tests::readers::npz` on arbitrary bytes (see that function for what is checked).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| bodykit_tests::readers::npz(data));
