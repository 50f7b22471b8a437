//! The instruction set this build was compiled for, checked against the CPU it starts on.
//!
//! `.cargo/config.toml` builds for x86-64-v3 (AVX2, FMA, BMI1/2, ...: Intel from Haswell,
//! 2013, AMD from Excavator, 2015). A CPU without one of these would stop at the first such
//! instruction with SIGILL and no word of why; [`check`] names what is missing and how to
//! build for that CPU instead. The results do not depend on the build: Rust never fuses
//! `a * b + c` into one rounding, so wider registers give the same bits (BENCHMARKS.md).

/// `Err(message)` where the CPU lacks an instruction set extension this build uses.
pub fn check() -> Result<(), String> {
    #[cfg(target_arch = "x86_64")]
    {
        let missing = x86::missing(&x86::Cpuid::read(), &x86::built());
        if !missing.is_empty() {
            return Err(format!(
                "this esail was compiled for x86-64-v3, but this CPU lacks {}; build it for \
                 this CPU instead: RUSTFLAGS=\"-C target-cpu=native\" cargo build --release \
                 (docs/guide/long-runs.md, The build)",
                missing.join(", ")
            ));
        }
    }
    Ok(())
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};

    /// The CPUID words that tell the x86-64-v3 extensions apart, and whether the operating
    /// system saves the 256-bit registers (without that, AVX instructions fault too).
    #[derive(Debug, Clone, Copy, Default)]
    pub struct Cpuid {
        pub leaf1_ecx: u32,
        pub leaf7_ebx: u32,
        pub ext1_ecx: u32,
        pub ymm_saved: bool,
    }

    impl Cpuid {
        pub fn read() -> Self {
            let max = __cpuid(0).eax;
            let ext_max = __cpuid(0x8000_0000).eax;
            let leaf1_ecx = __cpuid(1).ecx;
            let leaf7_ebx = if max >= 7 { __cpuid_count(7, 0).ebx } else { 0 };
            let ext1_ecx = if ext_max >= 0x8000_0001 {
                __cpuid(0x8000_0001).ecx
            } else {
                0
            };
            // XGETBV exists where the OS has enabled XSAVE (OSXSAVE); XCR0 bits 1 and 2:
            // the SSE and AVX register state is saved across context switches.
            let osxsave = leaf1_ecx & (1 << 27) != 0;
            // SAFETY: XGETBV is only executed where CPUID reports OSXSAVE, which is what
            // makes the instruction available.
            let ymm_saved = osxsave && unsafe { xcr0() } & 0b110 == 0b110;
            Self {
                leaf1_ecx,
                leaf7_ebx,
                ext1_ecx,
                ymm_saved,
            }
        }
    }

    /// XCR0, the register state the OS saves.
    ///
    /// # Safety
    /// Only where CPUID reports OSXSAVE.
    #[target_feature(enable = "xsave")]
    unsafe fn xcr0() -> u64 {
        // SAFETY: the caller checked OSXSAVE.
        unsafe { _xgetbv(0) }
    }

    /// Each extension: its name, whether this build uses it, and whether `cpu` has it.
    fn extensions(cpu: &Cpuid) -> [(&'static str, bool); 8] {
        let bit = |word: u32, b: u32| word & (1 << b) != 0;
        [
            ("AVX", bit(cpu.leaf1_ecx, 28) && cpu.ymm_saved),
            ("AVX2", bit(cpu.leaf7_ebx, 5) && cpu.ymm_saved),
            ("FMA", bit(cpu.leaf1_ecx, 12) && cpu.ymm_saved),
            ("F16C", bit(cpu.leaf1_ecx, 29)),
            ("MOVBE", bit(cpu.leaf1_ecx, 22)),
            ("BMI1", bit(cpu.leaf7_ebx, 3)),
            ("BMI2", bit(cpu.leaf7_ebx, 8)),
            ("LZCNT", bit(cpu.ext1_ecx, 5)),
        ]
    }

    /// The extensions of [`extensions`] this build was compiled with, in the same order.
    pub fn built() -> [bool; 8] {
        [
            cfg!(target_feature = "avx"),
            cfg!(target_feature = "avx2"),
            cfg!(target_feature = "fma"),
            cfg!(target_feature = "f16c"),
            cfg!(target_feature = "movbe"),
            cfg!(target_feature = "bmi1"),
            cfg!(target_feature = "bmi2"),
            cfg!(target_feature = "lzcnt"),
        ]
    }

    /// The extensions `built` uses that `cpu` lacks.
    pub fn missing(cpu: &Cpuid, built: &[bool; 8]) -> Vec<&'static str> {
        extensions(cpu)
            .into_iter()
            .zip(built)
            .filter(|&((_, has), &used)| used && !has)
            .map(|((name, _), _)| name)
            .collect()
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        /// CPUID words of an x86-64-v3 CPU: every bit [`extensions`] reads.
        fn v3() -> Cpuid {
            Cpuid {
                leaf1_ecx: 1 << 12 | 1 << 22 | 1 << 27 | 1 << 28 | 1 << 29,
                leaf7_ebx: 1 << 3 | 1 << 5 | 1 << 8,
                ext1_ecx: 1 << 5,
                ymm_saved: true,
            }
        }

        #[test]
        fn a_v3_cpu_lacks_nothing_of_a_v3_build() {
            assert!(missing(&v3(), &[true; 8]).is_empty());
        }

        #[test]
        fn an_avx_only_cpu_lacks_avx2_fma_and_the_bit_instructions() {
            // Sandy Bridge (2011): AVX, no AVX2, FMA, BMI, LZCNT, MOVBE or F16C.
            let sandy = Cpuid {
                leaf1_ecx: 1 << 27 | 1 << 28,
                leaf7_ebx: 0,
                ext1_ecx: 0,
                ymm_saved: true,
            };
            assert_eq!(
                missing(&sandy, &[true; 8]),
                ["AVX2", "FMA", "F16C", "MOVBE", "BMI1", "BMI2", "LZCNT"]
            );
            // A baseline build runs on it.
            assert!(missing(&sandy, &[false; 8]).is_empty());
        }

        #[test]
        fn avx_without_the_os_saving_its_registers_is_missing() {
            let cpu = Cpuid {
                ymm_saved: false,
                ..v3()
            };
            assert_eq!(missing(&cpu, &[true; 8]), ["AVX", "AVX2", "FMA"]);
        }

        #[test]
        fn the_cpu_running_the_tests_has_what_this_build_uses() {
            // The tests run at all, so the CPU has it; a check that says otherwise is wrong.
            assert_eq!(missing(&Cpuid::read(), &built()), Vec::<&str>::new());
        }
    }
}
