//! `drystack compare`: policies compared episode by episode from the
//! steps.csv files that `drystack evaluate --out` writes.

use clap::Args;
use drystack::plan::stats::{Paired, Summary};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Arguments of `drystack compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {
    /// steps.csv files of `drystack evaluate --out` (a folder stands for its steps.csv).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// The policy the others are compared with (default: the first one read). A policy
    /// that appears in several files is named POLICY@FOLDER, FOLDER the file's folder.
    #[arg(long)]
    baseline: Option<String>,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    json: bool,
}

/// An episode's last step: t, and IoU_t and AD_t there.
#[derive(Clone, Copy)]
struct Last {
    t: u64,
    iou: f64,
    ad: f64,
}

/// A policy's episodes: episode index → its last step.
type Episodes = BTreeMap<u64, Last>;

/// `pick` of the episodes `keys` of `e` (each one of `e`'s).
fn column<'a>(
    e: &Episodes,
    keys: impl Iterator<Item = &'a u64>,
    pick: fn(&Last) -> f64,
) -> Vec<f64> {
    keys.map(|k| pick(&e[k])).collect()
}

/// Each policy's episodes, and the file they were read from.
type Runs = Vec<(String, PathBuf, Episodes)>;
/// A policy's name and its IoU_T and AD_T summaries.
type Summaries = Vec<(String, Summary, Summary)>;
/// A policy's name and its IoU_T and AD_T paired against the baseline.
type Pairs = Vec<(String, Paired, Paired)>;

pub fn run(a: &CompareArgs) -> Result<(), String> {
    let read = read_runs(&a.files)?;
    let names = names_of(&read)?;
    let base = match &a.baseline {
        None => 0,
        Some(b) => names.iter().position(|n| n == b).ok_or_else(|| {
            format!(
                "--baseline {b}: no such policy; the files hold {}",
                names.join(", ")
            )
        })?,
    };
    let iou = |v: &Last| v.iou;
    let ad = |v: &Last| v.ad;
    let mut summaries = Vec::new();
    for (name, (_, _, e)) in names.iter().zip(&read) {
        summaries.push((
            name.clone(),
            Summary::of(&column(e, e.keys(), iou)),
            Summary::of(&column(e, e.keys(), ad)),
        ));
    }
    let base_eps = &read[base].2;
    let mut pairs = Vec::new();
    for (k, (name, (_, _, e))) in names.iter().zip(&read).enumerate() {
        if k == base {
            continue;
        }
        let common: Vec<u64> = e
            .keys()
            .filter(|ep| base_eps.contains_key(ep))
            .copied()
            .collect();
        if common.is_empty() {
            return Err(format!(
                "{name} and {} share no episode: compare runs of the same seed",
                names[base]
            ));
        }
        let pair = |pick: fn(&Last) -> f64| {
            Paired::of(
                &column(base_eps, common.iter(), pick),
                &column(e, common.iter(), pick),
            )
        };
        pairs.push((name.clone(), pair(iou), pair(ad)));
    }
    if a.json {
        print_json(&names[base], &summaries, &pairs);
    } else {
        print_tables(&names, &names[base], &summaries, &pairs);
    }
    Ok(())
}

/// The runs of `files` (a steps.csv, or a folder holding one), in order.
fn read_runs(files: &[PathBuf]) -> Result<Runs, String> {
    let mut read: Runs = Vec::new();
    for f in files {
        let path = if f.is_dir() {
            f.join("steps.csv")
        } else {
            f.clone()
        };
        for (policy, episodes) in read_steps(&path)? {
            read.push((policy, path.clone(), episodes));
        }
    }
    Ok(read)
}

/// The policies' names: one that repeats across files gets its folder's name.
fn names_of(read: &Runs) -> Result<Vec<String>, String> {
    let names: Vec<String> = read
        .iter()
        .map(|(p, path, _)| {
            if read.iter().filter(|(q, _, _)| q == p).count() > 1 {
                format!("{p}@{}", folder_name(path))
            } else {
                p.clone()
            }
        })
        .collect();
    if let Some(dup) = names
        .iter()
        .find(|n| names.iter().filter(|m| m == n).count() > 1)
    {
        return Err(format!(
            "policy {dup} appears twice; give each run its own folder"
        ));
    }
    Ok(names)
}

/// The comparison as one JSON object.
fn print_json(baseline: &str, summaries: &Summaries, pairs: &Pairs) {
    let policies: Vec<_> = summaries
        .iter()
        .map(|(n, i, d)| serde_json::json!({ "policy": n, "iou": i, "ad": d }))
        .collect();
    let paired: Vec<_> = pairs
        .iter()
        .map(|(n, i, d)| serde_json::json!({ "policy": n, "iou": i, "ad": d }))
        .collect();
    let out = serde_json::json!({
        "baseline": baseline,
        "policies": policies,
        "paired": paired,
    });
    println!("{out}");
}

/// The summaries and the paired differences as tables.
fn print_tables(names: &[String], baseline: &str, summaries: &Summaries, pairs: &Pairs) {
    let width = names.iter().map(|n| n.len()).max().unwrap_or(6).max(6) + 2;
    println!(
        "{:<width$}{:>9}{:>18}{:>18}",
        "policy", "episodes", "IoU_T", "AD_T"
    );
    for (n, i, d) in summaries {
        println!(
            "{n:<width$}{:>9}{:>18}{:>18}",
            i.n,
            format!("{:.4} ± {:.4}", i.mean, i.sem),
            format!("{:.4} ± {:.4}", d.mean, d.sem)
        );
    }
    println!("mean ± standard error of the mean over each policy's episodes; T is each episode's last step");
    if pairs.is_empty() {
        return;
    }
    println!();
    println!(
        "paired against {} (the policy minus it, on the episodes both ran):",
        baseline
    );
    println!(
        "{:<width$}{:>9}{:>20}{:>7}{:>10}{:>20}{:>7}{:>10}",
        "policy", "episodes", "ΔIoU_T", "t", "+/−", "ΔAD_T", "t", "+/−"
    );
    for (n, i, d) in pairs {
        println!(
            "{n:<width$}{:>9}{:>20}{:>7.2}{:>10}{:>20}{:>7.2}{:>10}",
            i.n,
            format!("{:+.4} ± {:.4}", i.mean, i.sem),
            i.t(),
            format!("{}/{}", i.wins, i.losses),
            format!("{:+.4} ± {:.4}", d.mean, d.sem),
            d.t(),
            format!("{}/{}", d.wins, d.losses),
        );
    }
    println!(
        "mean difference ± its standard error; t = mean / standard error; +/− episodes above/below"
    );
}

/// The folder a steps.csv lies in, to tell two runs of one policy apart.
fn folder_name(path: &Path) -> String {
    path.parent().and_then(Path::file_name).map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// Each policy's episodes in a steps.csv ([`super::evaluate::STEPS_HEADER`]), in
/// the order the policies first appear.
fn read_steps(path: &Path) -> Result<Vec<(String, Episodes)>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let mut lines = text.lines();
    const HEADER: &str = super::evaluate::STEPS_HEADER;
    match lines.next() {
        Some(h) if h.trim() == HEADER => {}
        other => {
            return Err(format!(
                "{}: not a steps.csv of drystack evaluate: its first line is {:?}, not {HEADER:?}",
                path.display(),
                other.unwrap_or("")
            ))
        }
    }
    let mut out: Vec<(String, Episodes)> = Vec::new();
    for (k, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let bad = |what: &str| format!("{}: line {}: {what}: {line:?}", path.display(), k + 2);
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 5 {
            return Err(bad("expected 5 fields"));
        }
        let int = |s: &str| {
            s.trim()
                .parse::<u64>()
                .map_err(|_| bad("not a whole number"))
        };
        let real = |s: &str| match s.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(bad("not a finite number")),
        };
        let (episode, t, iou, ad) = (int(f[1])?, int(f[2])?, real(f[3])?, real(f[4])?);
        let k = match out.iter().position(|(p, _)| p == f[0]) {
            Some(k) => k,
            None => {
                out.push((f[0].to_string(), Episodes::new()));
                out.len() - 1
            }
        };
        let last = Last { t, iou, ad };
        let entry = out[k].1.entry(episode).or_insert(last);
        if t >= entry.t {
            *entry = last;
        }
    }
    if out.is_empty() {
        return Err(format!("{}: no steps", path.display()));
    }
    Ok(out)
}
