//! `pam subsample`: random, equidistant and k-means selection.

use crate::common::{col, Dir};

#[test]
fn three_methods_select_distinct_rows_and_keep_columns() {
    let d = Dir::new();
    d.ok(&[
        "record",
        "--excite",
        "mixed",
        "--duration",
        "20",
        "--seed",
        "1",
        "-o",
        "m.parquet",
    ]);
    let all = d.read("m.parquet");
    for method in ["random", "equidistant", "kmeans"] {
        let out = format!("{method}.parquet");
        d.ok(&[
            "subsample",
            "m.parquet",
            "--method",
            method,
            "-n",
            "50",
            "--seed",
            "2",
            "-o",
            &out,
        ]);
        let s = d.read(&out);
        assert_eq!(s.nrows(), 50, "{method}");
        assert_eq!(s.names(), all.names());
        let t = col(&s, "t");
        assert!(
            t.windows(2).all(|w| w[0] < w[1]),
            "{method}: time order, no duplicates"
        );
        // Every selected row is a row of the input.
        let src = col(&all, "t");
        for (i, ti) in t.iter().enumerate() {
            let k = src.iter().position(|x| x == ti).unwrap();
            assert_eq!(col(&all, "p_3")[k], col(&s, "p_3")[i]);
        }
    }
    let e = d.read("equidistant.parquet");
    assert_eq!(col(&e, "t")[0], 0.0);
    assert_eq!(
        *col(&e, "t").last().unwrap(),
        *col(&all, "t").last().unwrap()
    );
}

#[test]
fn kmeans_covers_the_state_space_better_than_random() {
    // k-means picks distinctive points: every recorded state lies closer (standardised
    // Euclidean distance) to the nearest selected one than with a random selection.
    let d = Dir::new();
    d.ok(&[
        "record",
        "--excite",
        "mixed",
        "--duration",
        "30",
        "--seed",
        "4",
        "-o",
        "m.parquet",
    ]);
    d.ok(&[
        "filter",
        "m.parquet",
        "--columns",
        "q_*",
        "--derivatives",
        "-o",
        "f.parquet",
    ]);
    let all = d.read("f.parquet");
    let names: Vec<String> = (0..4)
        .flat_map(|j| [format!("q_{j}"), format!("dq_{j}")])
        .collect();
    let stats: Vec<(f64, f64)> = names
        .iter()
        .map(|c| {
            let v = col(&all, c);
            let m = v.iter().sum::<f64>() / v.len() as f64;
            let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
            (m, s)
        })
        .collect();
    let point = |t: &pam::data::Table, i: usize| -> Vec<f64> {
        names
            .iter()
            .zip(&stats)
            .map(|(c, (m, s))| (col(t, c)[i] - m) / s)
            .collect()
    };
    let coverage = |method: &str, seed: &str| {
        let out = format!("{method}{seed}.parquet");
        d.ok(&[
            "subsample",
            "f.parquet",
            "--method",
            method,
            "-n",
            "40",
            "--columns",
            "q_*,dq_*",
            "--seed",
            seed,
            "-o",
            &out,
        ]);
        let s = d.read(&out);
        let sel: Vec<Vec<f64>> = (0..s.nrows()).map(|i| point(&s, i)).collect();
        (0..all.nrows())
            .map(|i| {
                let x = point(&all, i);
                sel.iter()
                    .map(|c| c.iter().zip(&x).map(|(a, b)| (a - b).powi(2)).sum::<f64>())
                    .fold(f64::MAX, f64::min)
            })
            .sum::<f64>()
    };
    for seed in ["5", "6", "7"] {
        let (k, r) = (coverage("kmeans", seed), coverage("random", seed));
        assert!(k < 0.8 * r, "seed {seed}: k-means {k} vs random {r}");
    }
}

#[test]
fn seeded_selection() {
    let d = Dir::new();
    d.ok(&["record", "--duration", "5", "-o", "m.parquet"]);
    let sel = |seed: &str| {
        let r = d.ok(&[
            "subsample",
            "m.parquet",
            "--method",
            "random",
            "-n",
            "10",
            "--seed",
            seed,
            "--format",
            "csv",
        ]);
        r.stdout
    };
    assert_eq!(sel("1"), sel("1"));
    assert_ne!(sel("1"), sel("2"));
}
