//! Counter-based random numbers: every value is a hash of (seed, frame, pixel, sample,
//! purpose, index), so a frame is bit-identical whatever thread renders which tile, in
//! whatever order, on whichever farm task.

/// splitmix64's finaliser: a bijective 64-bit mix with good avalanche.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// What a random number is for; each purpose draws from its own stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// Position inside the pixel.
    Pixel = 1,
    /// Point on the lens.
    Lens = 2,
    /// The stratum jitter shared by all wavelengths of a pixel sample.
    Wavelength = 3,
    /// Points on lights for shadow rays.
    Light = 4,
    /// Everything a caustic photon draws: its light, origin, direction, jitter and
    /// Russian-roulette choices, in the order it meets them.
    Photon = 5,
}

/// The random stream of one camera sample.
#[derive(Clone, Debug)]
pub struct Sampler {
    key: u64,
    light_counter: u64,
}

impl Sampler {
    /// The stream of sample `sample` of pixel `pixel` in `frame`.
    pub fn new(seed: u64, frame: u32, pixel: u32, sample: u32) -> Sampler {
        let key = mix64(
            mix64(mix64(seed ^ 0x9e37_79b9_7f4a_7c15) ^ frame as u64)
                ^ ((pixel as u64) << 32 | sample as u64),
        );
        Sampler {
            key,
            light_counter: 0,
        }
    }

    /// The stream of caustic photon `index` of photon pass `pass`. The frame number is left
    /// out on purpose: a photon whose path meets only what does not move draws the same
    /// numbers every frame, so the static part of a turntable's caustic does not flicker.
    /// The key is salted so no photon shares a camera sample's stream.
    pub fn photon(seed: u64, pass: u32, index: u32) -> Sampler {
        let key = mix64(
            mix64(mix64(seed ^ 0x6a09_e667_f3bc_c909) ^ 0x5048_4f54_4f4e)
                ^ ((pass as u64) << 32 | index as u64),
        );
        Sampler {
            key,
            light_counter: 0,
        }
    }

    /// The next number of a photon's stream.
    #[inline]
    pub fn next_photon(&mut self) -> f32 {
        self.light_counter += 1;
        self.get(Purpose::Photon, self.light_counter)
    }

    /// A uniform number in [0, 1) for `purpose` and `index`.
    #[inline]
    pub fn get(&self, purpose: Purpose, index: u64) -> f32 {
        let h = mix64(self.key ^ mix64((purpose as u64) << 56 ^ index));
        // 24 high bits: every value is exactly representable and below 1.
        (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    /// The next number of the light-sampling stream (the tracer visits hits in a fixed
    /// order, so the counter is deterministic too).
    #[inline]
    pub fn next_light(&mut self) -> f32 {
        self.light_counter += 1;
        self.get(Purpose::Light, self.light_counter)
    }
}

/// Van der Corput radical inverse in base 2.
#[inline]
pub fn radical_inverse2(i: u32) -> f32 {
    (i.reverse_bits() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}
