//! Sets of rocks: the thesis's standard 5500-rock set (generated lazily from
//! a fixed seed), generated sets, and folders of OBJ + URDF files.

use super::generate::RockParams;
use super::model::{Rock, RockError};
use std::path::Path;
use std::sync::{Arc, OnceLock};

/// Seed of the standard rock set.
pub const STANDARD_SEED: u64 = 20_201_109;
/// Rocks per irregularity group in the standard set.
pub const STANDARD_GROUP_SIZE: usize = 500;
/// Held-out rocks at the end of each group of 500 (10 %).
pub const HELD_OUT_PER_500: usize = 50;

/// The standard set's irregularities: 0.50, 0.55, …, 1.00.
pub fn standard_irregularities() -> Vec<f64> {
    (0..=10).map(|k| (50 + 5 * k) as f64 / 100.0).collect()
}

/// The group number of an irregularity: round(100·ς), as in `75_012`.
pub fn group_of(irregularity: f64) -> u32 {
    (irregularity * 100.0).round() as u32
}

/// Digits of the index in file names: enough for `count - 1` (at least 1), as the reference does.
pub fn index_digits(count: usize) -> usize {
    count.saturating_sub(1).max(1).to_string().len()
}

/// The seed of rock `index` of group `group` in a set seeded with `seed`
/// (splitmix64 of the three), so any rock can be made on its own.
pub fn rock_seed(seed: u64, group: u32, index: usize) -> u64 {
    let mut z = seed ^ (u64::from(group) << 32) ^ index as u64;
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

enum Source {
    Generated(RockParams),
    Loaded,
}

struct Entry {
    name: String,
    group: String,
    source: Source,
    rock: OnceLock<Rock>,
}

/// A list of rocks, by index. Generated rocks are made on first use and kept;
/// clones and splits share them. Safe to use from several threads.
#[derive(Clone)]
pub struct RockSet {
    entries: Arc<Vec<Entry>>,
    indices: Arc<Vec<usize>>,
}

impl std::fmt::Debug for RockSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RockSet({} rocks)", self.len())
    }
}

impl RockSet {
    /// The thesis's standard set: 500 rocks for each ς ∈ {0.50, 0.55, …, 1.00},
    /// 3 subdivisions, r_max = 0.0625 m, from [`STANDARD_SEED`]. Nothing is
    /// generated until a rock is used.
    pub fn standard() -> RockSet {
        Self::generated(
            &standard_irregularities(),
            STANDARD_GROUP_SIZE,
            STANDARD_SEED,
            3,
            0.0625,
        )
        .unwrap_or_else(|_| unreachable!("the standard parameters are valid"))
    }

    /// `count` rocks for each irregularity, named `GG_III` (GG = round(100·ς)).
    pub fn generated(
        irregularities: &[f64],
        count: usize,
        seed: u64,
        subdivisions: u32,
        radius: f64,
    ) -> Result<RockSet, RockError> {
        if count == 0 {
            return Err(RockError::Generate(super::generate::GenerateError::Count));
        }
        let digits = index_digits(count);
        let mut entries = Vec::with_capacity(irregularities.len() * count);
        for &s in irregularities {
            let group = group_of(s);
            for i in 0..count {
                let params = RockParams {
                    irregularity: s,
                    subdivisions,
                    radius,
                    seed: rock_seed(seed, group, i),
                };
                params.validate()?;
                entries.push(Entry {
                    name: format!("{group}_{i:0digits$}"),
                    group: group.to_string(),
                    source: Source::Generated(params),
                    rock: OnceLock::new(),
                });
            }
        }
        Ok(Self::from_entries(entries))
    }

    /// The set a command line names: `standard`, `train`, `test` (the
    /// held-out standard rocks) or a folder of OBJ + URDF rocks.
    pub fn named(name: &str) -> Result<RockSet, RockError> {
        Ok(match name {
            "standard" => RockSet::standard(),
            "train" => RockSet::standard().train(),
            "test" => RockSet::standard().test(),
            dir => RockSet::from_dir(Path::new(dir))?,
        })
    }

    /// Every `*.urdf` rock of a folder (with the OBJ it names), sorted by
    /// name; the stackrl originals load as they are. Meshes must be closed.
    pub fn from_dir(dir: impl AsRef<Path>) -> Result<RockSet, RockError> {
        let dir = dir.as_ref();
        let read = std::fs::read_dir(dir).map_err(|e| {
            RockError::File(super::error::FileError::io(dir, "cannot read folder", &e))
        })?;
        let mut paths: Vec<_> = read
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "urdf"))
            .collect();
        paths.sort();
        if paths.is_empty() {
            return Err(RockError::File(super::error::FileError::new(
                dir,
                None,
                "no .urdf rocks in folder",
            )));
        }
        use rayon::prelude::*;
        let rocks: Result<Vec<Rock>, RockError> = paths
            .par_iter()
            .map(|p| Rock::from_urdf(p, false))
            .collect();
        Ok(Self::from_rocks(rocks?))
    }

    /// A set of given rocks, in order.
    pub fn from_rocks(rocks: Vec<Rock>) -> RockSet {
        let entries = rocks
            .into_iter()
            .map(|r| {
                let group = r.name.split('_').next().unwrap_or("").to_string();
                let cell = OnceLock::new();
                let name = r.name.clone();
                let _ = cell.set(r);
                Entry {
                    name,
                    group,
                    source: Source::Loaded,
                    rock: cell,
                }
            })
            .collect();
        Self::from_entries(entries)
    }

    fn from_entries(entries: Vec<Entry>) -> RockSet {
        let indices = (0..entries.len()).collect();
        RockSet {
            entries: Arc::new(entries),
            indices: Arc::new(indices),
        }
    }

    /// Number of rocks.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// True when the set has no rock.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// Name of rock `k`.
    pub fn name(&self, k: usize) -> Option<&str> {
        self.indices.get(k).map(|&i| self.entries[i].name.as_str())
    }

    /// Rock `k`, generated on first use.
    pub fn get(&self, k: usize) -> Result<&Rock, RockError> {
        let i = *self.indices.get(k).ok_or(RockError::Index {
            index: k,
            len: self.len(),
        })?;
        let e = &self.entries[i];
        if let Some(r) = e.rock.get() {
            return Ok(r);
        }
        match &e.source {
            Source::Generated(p) => {
                let rock = Rock::generate(e.name.clone(), p)?;
                Ok(e.rock.get_or_init(|| rock))
            }
            Source::Loaded => unreachable!("loaded rocks are stored at construction"),
        }
    }

    /// Generates every rock not made yet, on all cores.
    pub fn materialize(&self) -> Result<(), RockError> {
        use rayon::prelude::*;
        (0..self.len())
            .into_par_iter()
            .try_for_each(|k| self.get(k).map(|_| ()))
    }

    fn split(&self, held_out: bool) -> RockSet {
        // Groups are runs of equal prefix; the last 10 % of each (50 of 500) are held out.
        let mut out = Vec::new();
        let mut start = 0;
        while start < self.indices.len() {
            let g = &self.entries[self.indices[start]].group;
            let mut end = start;
            while end < self.indices.len() && &self.entries[self.indices[end]].group == g {
                end += 1;
            }
            let n = end - start;
            let held = n * HELD_OUT_PER_500 / STANDARD_GROUP_SIZE;
            let cut = end - held;
            if held_out {
                out.extend_from_slice(&self.indices[cut..end]);
            } else {
                out.extend_from_slice(&self.indices[start..cut]);
            }
            start = end;
        }
        RockSet {
            entries: Arc::clone(&self.entries),
            indices: Arc::new(out),
        }
    }

    /// The training rocks: all but the last 10 % of each group (450 of 500).
    pub fn train(&self) -> RockSet {
        self.split(false)
    }

    /// The held-out evaluation rocks: the last 10 % of each group (50 of 500).
    pub fn test(&self) -> RockSet {
        self.split(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_standard_set_is_lazy_reproducible_and_split() {
        let s = RockSet::standard();
        assert_eq!(s.len(), 5500);
        assert_eq!(s.name(0), Some("50_000"));
        assert_eq!(s.name(5499), Some("100_499"));
        let a = s.get(1234).unwrap().clone();
        let b = RockSet::standard().get(1234).unwrap().clone();
        assert_eq!(a, b);
        assert_eq!(a.name, "60_234");
        assert_eq!(a.params.unwrap().irregularity, 0.6);
        let test = s.test();
        let train = s.train();
        assert_eq!((test.len(), train.len()), (550, 4950));
        assert_eq!(test.name(0), Some("50_450"));
        assert_eq!(train.name(450), Some("55_000"));
        assert_eq!(test.get(0).unwrap(), s.get(450).unwrap());
        assert!(matches!(
            s.get(5500),
            Err(RockError::Index {
                index: 5500,
                len: 5500
            })
        ));
    }

    #[test]
    fn bad_generation_parameters_are_errors() {
        assert!(RockSet::generated(&[0.5], 0, 1, 3, 0.0625).is_err());
        assert!(RockSet::generated(&[1.5], 10, 1, 3, 0.0625).is_err());
        assert!(RockSet::generated(&[0.0], 10, 1, 3, 0.0625).is_err());
    }
}
