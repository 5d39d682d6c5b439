//! Sweeps split over machines: a list of jobs (one line each), the shard of it one machine
//! runs, the part file that shard writes with its provenance, and the merge of the parts into
//! exactly the bytes one machine would have written.
//!
//! Job k (1-based, in the list's order) belongs to shard i of n when `(k - 1) % n == i - 1`,
//! so every shard gets a spread of the list (a list ordered by configuration gives each
//! shard some of each). A part keeps, per job, its line, its rows (what the job printed) and
//! its seconds; the merge checks that the parts are of one list, one pam and one split,
//! that every shard is there once and every job once in its own shard, and writes the header
//! and the rows in the list's order. Hosts, times and the shard count stay in the parts: the
//! merged bytes are those of the unsharded run.

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

/// The first line of a part file.
pub const PART_MAGIC: &str = "#pam-sweep-part 1";

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SweepError {
    #[error("shard `{0}`: expected I/N with 1 <= I <= N (e.g. 2/4)")]
    BadShard(String),
    #[error("{0}")]
    Slurm(String),
    #[error("no job in the list (every line is empty or a comment)")]
    EmptyList,
    #[error("line {line}: {what}")]
    BadPart { line: usize, what: String },
    #[error("not a part of `pam sweep` (its first line is not `{PART_MAGIC}`)")]
    NotAPart,
    #[error("no part to merge")]
    NoParts,
    #[error("{part}: {what}")]
    Mismatch { part: String, what: String },
}

/// Shard `index` of `count` (1-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The whole list.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Whether job `k` (1-based) is this shard's.
    pub fn owns(&self, k: usize) -> bool {
        (k - 1) % self.count == self.index - 1
    }

    /// The shard of a Slurm array task (`SLURM_ARRAY_TASK_ID` among `SLURM_ARRAY_TASK_MIN`
    /// .. `SLURM_ARRAY_TASK_MAX`, step 1, `SLURM_ARRAY_TASK_COUNT` tasks), or `None` outside
    /// an array. `var` reads the environment.
    pub fn from_slurm(var: impl Fn(&str) -> Option<String>) -> Result<Option<Shard>, SweepError> {
        let Some(id) = var("SLURM_ARRAY_TASK_ID") else {
            return Ok(None);
        };
        let num = |name: &str| -> Result<usize, SweepError> {
            let v = var(name).ok_or_else(|| {
                SweepError::Slurm(format!("SLURM_ARRAY_TASK_ID is set but {name} is not"))
            })?;
            v.trim()
                .parse()
                .map_err(|_| SweepError::Slurm(format!("{name} `{v}` is not a whole number")))
        };
        let id: usize = id.trim().parse().map_err(|_| {
            SweepError::Slurm(format!("SLURM_ARRAY_TASK_ID `{id}` is not a whole number"))
        })?;
        let (min, count) = (num("SLURM_ARRAY_TASK_MIN")?, num("SLURM_ARRAY_TASK_COUNT")?);
        if let Some(step) = var("SLURM_ARRAY_TASK_STEP") {
            if step.trim() != "1" {
                return Err(SweepError::Slurm(format!(
                    "SLURM_ARRAY_TASK_STEP is {step}: a sweep's array must be contiguous (--array=1-N)"
                )));
            }
        }
        if id < min || id - min >= count {
            return Err(SweepError::Slurm(format!(
                "SLURM_ARRAY_TASK_ID {id} is not within the array's {count} tasks from {min} \
                 (a sweep's array must be contiguous, --array=1-N)"
            )));
        }
        Ok(Some(Shard {
            index: id - min + 1,
            count,
        }))
    }
}

impl FromStr for Shard {
    type Err = SweepError;
    fn from_str(s: &str) -> Result<Shard, SweepError> {
        let bad = || SweepError::BadShard(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A list of jobs: every line that is neither empty nor a `#` comment is one job, numbered
/// from 1 in order; `crc` is the CRC-32 of the whole text (parts of another list do not merge).
#[derive(Debug, Clone, PartialEq)]
pub struct JobList {
    pub jobs: Vec<String>,
    pub crc: u32,
}

impl JobList {
    pub fn parse(text: &str) -> Result<JobList, SweepError> {
        let jobs: Vec<String> = text
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .map(str::to_string)
            .collect();
        if jobs.is_empty() {
            return Err(SweepError::EmptyList);
        }
        Ok(JobList {
            jobs,
            crc: crc32fast::hash(text.as_bytes()),
        })
    }

    /// This shard's jobs: (number, line).
    pub fn shard(&self, shard: Shard) -> Vec<(usize, &str)> {
        (1..=self.jobs.len())
            .filter(|&k| shard.owns(k))
            .map(|k| (k, self.jobs[k - 1].as_str()))
            .collect()
    }
}

/// One job's result in a part.
#[derive(Debug, Clone, PartialEq)]
pub struct JobResult {
    pub job: usize,
    pub line: String,
    pub seconds: f64,
    /// What the job printed, line by line.
    pub rows: Vec<String>,
}

/// What one shard ran: the sweep, the list it came from, the pam that ran it, the shard, the
/// header of the rows, where and when, and every job's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    pub sweep: String,
    pub jobs: usize,
    pub list_crc: u32,
    pub pam: String,
    pub shard: Shard,
    pub header: Option<String>,
    /// Provenance that does not take part in the merged bytes (host, start, command).
    pub provenance: BTreeMap<String, String>,
    pub results: Vec<JobResult>,
}

fn one_line(s: &str) -> String {
    s.replace(['\n', '\r'], " ")
}

impl Part {
    /// The part file: `#key value` lines, then per job its rows (`R k row`) and its end
    /// (`J k seconds line`).
    pub fn to_text(&self) -> String {
        let mut t = format!("{PART_MAGIC}\n");
        t += &format!("#sweep {}\n", one_line(&self.sweep));
        t += &format!("#list {} {:08x}\n", self.jobs, self.list_crc);
        t += &format!("#pam {}\n", one_line(&self.pam));
        t += &format!("#shard {}\n", self.shard);
        if let Some(h) = &self.header {
            t += &format!("#header {}\n", one_line(h));
        }
        for (k, v) in &self.provenance {
            t += &format!("#{} {}\n", one_line(k).replace(' ', "_"), one_line(v));
        }
        for r in &self.results {
            for row in &r.rows {
                t += &format!("R {} {}\n", r.job, one_line(row));
            }
            t += &format!("J {} {:.3} {}\n", r.job, r.seconds, one_line(&r.line));
        }
        t
    }

    pub fn parse(text: &str) -> Result<Part, SweepError> {
        let mut lines = text.lines().enumerate();
        match lines.next() {
            Some((_, l)) if l == PART_MAGIC => {}
            _ => return Err(SweepError::NotAPart),
        }
        let bad = |line: usize, what: &str| SweepError::BadPart {
            line: line + 1,
            what: what.to_string(),
        };
        let mut keys: BTreeMap<String, String> = BTreeMap::new();
        let mut results: Vec<JobResult> = Vec::new();
        let mut rows: Vec<String> = Vec::new();
        let mut rows_of: Option<usize> = None;
        for (i, l) in lines {
            if let Some(kv) = l.strip_prefix('#') {
                if !results.is_empty() || rows_of.is_some() {
                    return Err(bad(i, "a `#` line after the jobs began"));
                }
                let (k, v) = kv.split_once(' ').unwrap_or((kv, ""));
                keys.insert(k.to_string(), v.to_string());
                continue;
            }
            let (tag, rest) = l
                .split_once(' ')
                .ok_or_else(|| bad(i, "not a part's line"))?;
            let (k, rest) = rest.split_once(' ').unwrap_or((rest, ""));
            let k: usize = k
                .parse()
                .ok()
                .filter(|&k| k >= 1)
                .ok_or_else(|| bad(i, "a job's number is not a whole number >= 1"))?;
            match tag {
                "R" => {
                    if rows_of.is_some_and(|j| j != k) {
                        return Err(bad(i, "rows of two jobs without the end of the first"));
                    }
                    rows_of = Some(k);
                    rows.push(rest.to_string());
                }
                "J" => {
                    if rows_of.is_some_and(|j| j != k) {
                        return Err(bad(i, "a job's end after another job's rows"));
                    }
                    let (secs, line) = rest.split_once(' ').unwrap_or((rest, ""));
                    let seconds: f64 = secs
                        .parse()
                        .ok()
                        .filter(|s: &f64| s.is_finite() && *s >= 0.0)
                        .ok_or_else(|| bad(i, "a job's seconds are not a number >= 0"))?;
                    results.push(JobResult {
                        job: k,
                        line: line.to_string(),
                        seconds,
                        rows: std::mem::take(&mut rows),
                    });
                    rows_of = None;
                }
                _ => return Err(bad(i, "not a part's line (R, J or #)")),
            }
        }
        if let Some(k) = rows_of {
            return Err(SweepError::BadPart {
                line: text.lines().count(),
                what: format!("job {k}'s rows without its end (a cut file?)"),
            });
        }
        let mut need = |k: &str| -> Result<String, SweepError> {
            keys.remove(k).ok_or_else(|| SweepError::BadPart {
                line: 1,
                what: format!("no `#{k}` line"),
            })
        };
        let sweep = need("sweep")?;
        let list = need("list")?;
        let bad_list = || SweepError::BadPart {
            line: 1,
            what: format!("`#list {list}`: expected the job count and a CRC-32 in hex"),
        };
        let (n, crc) = list.split_once(' ').ok_or_else(bad_list)?;
        let jobs: usize = n.parse().map_err(|_| bad_list())?;
        let list_crc = u32::from_str_radix(crc, 16).map_err(|_| bad_list())?;
        let pam = need("pam")?;
        let shard: Shard = need("shard")?
            .parse()
            .map_err(|e: SweepError| SweepError::BadPart {
                line: 1,
                what: e.to_string(),
            })?;
        let header = keys.remove("header");
        Ok(Part {
            sweep,
            jobs,
            list_crc,
            pam,
            shard,
            header,
            provenance: keys,
            results,
        })
    }
}

/// The merge of a sweep's parts.
#[derive(Debug, Clone, PartialEq)]
pub struct Merged {
    /// The header (when the sweep has one) and every row in the list's order.
    pub text: String,
    pub jobs: usize,
    pub shards: usize,
    /// The jobs' seconds summed, and the slowest job's.
    pub seconds: f64,
    pub slowest: (usize, f64),
}

/// Merges the parts `(name, part)` of one sweep: refused unless they are of the same sweep,
/// list, pam, header and shard count, every shard once, every job of the list once and in
/// its own shard.
pub fn merge(parts: &[(String, Part)]) -> Result<Merged, SweepError> {
    let ((first_name, first), rest) = parts.split_first().ok_or(SweepError::NoParts)?;
    let mismatch = |part: &str, what: String| SweepError::Mismatch {
        part: part.to_string(),
        what,
    };
    for (name, p) in rest {
        let differs = |what: &str, a: String, b: String| {
            mismatch(name, format!("{what} {a}, but {first_name}'s is {b}"))
        };
        if p.sweep != first.sweep {
            return Err(differs("sweep", p.sweep.clone(), first.sweep.clone()));
        }
        if (p.jobs, p.list_crc) != (first.jobs, first.list_crc) {
            return Err(differs(
                "a list of",
                format!("{} jobs (crc {:08x})", p.jobs, p.list_crc),
                format!("{} jobs (crc {:08x})", first.jobs, first.list_crc),
            ));
        }
        if p.pam != first.pam {
            return Err(differs("pam", p.pam.clone(), first.pam.clone()));
        }
        if p.header != first.header {
            return Err(differs(
                "header",
                format!("{:?}", p.header),
                format!("{:?}", first.header),
            ));
        }
        if p.shard.count != first.shard.count {
            return Err(differs(
                "a split into",
                format!("{} shards", p.shard.count),
                format!("{} shards", first.shard.count),
            ));
        }
    }
    let count = first.shard.count;
    let mut by_shard: BTreeMap<usize, &str> = BTreeMap::new();
    for (name, p) in parts {
        if let Some(other) = by_shard.insert(p.shard.index, name) {
            return Err(mismatch(name, format!("shard {} is also {other}", p.shard)));
        }
    }
    if let Some(i) = (1..=count).find(|i| !by_shard.contains_key(i)) {
        return Err(mismatch(
            first_name,
            format!("shard {i}/{count} is missing: merge needs every shard's part"),
        ));
    }
    let mut done: Vec<Option<&JobResult>> = vec![None; first.jobs];
    for (name, p) in parts {
        for r in &p.results {
            if r.job > first.jobs {
                return Err(mismatch(
                    name,
                    format!("job {} is beyond the list's {}", r.job, first.jobs),
                ));
            }
            if !p.shard.owns(r.job) {
                return Err(mismatch(
                    name,
                    format!("job {} is not shard {}'s", r.job, p.shard),
                ));
            }
            if done[r.job - 1].replace(r).is_some() {
                return Err(mismatch(name, format!("job {} twice", r.job)));
            }
        }
        if let Some(k) = (1..=first.jobs).find(|&k| p.shard.owns(k) && done[k - 1].is_none()) {
            return Err(mismatch(
                name,
                format!("job {k} of shard {} has no result", p.shard),
            ));
        }
    }
    let mut text = String::new();
    if let Some(h) = &first.header {
        text += h;
        text.push('\n');
    }
    let (mut seconds, mut slowest) = (0.0, (1, 0.0));
    for r in done.iter().flatten() {
        for row in &r.rows {
            text += row;
            text.push('\n');
        }
        seconds += r.seconds;
        if r.seconds > slowest.1 {
            slowest = (r.job, r.seconds);
        }
    }
    Ok(Merged {
        text,
        jobs: first.jobs,
        shards: count,
        seconds,
        slowest,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part_of(list: &JobList, shard: Shard) -> Part {
        Part {
            sweep: "t".into(),
            jobs: list.jobs.len(),
            list_crc: list.crc,
            pam: "0.1.0".into(),
            shard,
            header: Some("a,b".into()),
            provenance: BTreeMap::from([("host".to_string(), format!("h{}", shard.index))]),
            results: list
                .shard(shard)
                .into_iter()
                .map(|(k, line)| JobResult {
                    job: k,
                    line: line.to_string(),
                    seconds: k as f64 / 10.0,
                    // Job k prints k rows (job 3 none: a job may print nothing).
                    rows: (0..k % 3).map(|r| format!("{line},{r}")).collect(),
                })
                .collect(),
        }
    }

    #[test]
    fn shards_split_the_list_round_robin_and_cover_it_once() {
        let s: Shard = "2/3".parse().unwrap();
        assert_eq!((s.index, s.count), (2, 3));
        let owned: Vec<usize> = (1..=8).filter(|&k| s.owns(k)).collect();
        assert_eq!(owned, [2, 5, 8]);
        for n in 1..6 {
            for k in 1..30 {
                let owners = (1..=n)
                    .filter(|&i| Shard { index: i, count: n }.owns(k))
                    .count();
                assert_eq!(owners, 1);
            }
        }
        for bad in ["0/3", "4/3", "3", "a/b", "1/0", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_slurm_array_task_is_its_shard() {
        let env = |id: &'static str, min: &'static str, count: &'static str| {
            move |k: &str| match k {
                "SLURM_ARRAY_TASK_ID" => Some(id.to_string()),
                "SLURM_ARRAY_TASK_MIN" => Some(min.to_string()),
                "SLURM_ARRAY_TASK_COUNT" => Some(count.to_string()),
                _ => None,
            }
        };
        assert_eq!(Shard::from_slurm(|_| None), Ok(None));
        let s = Shard::from_slurm(env("3", "1", "4")).unwrap().unwrap();
        assert_eq!(s, Shard { index: 3, count: 4 });
        // An array from 0 (--array=0-3).
        let s = Shard::from_slurm(env("0", "0", "4")).unwrap().unwrap();
        assert_eq!(s, Shard { index: 1, count: 4 });
        assert!(Shard::from_slurm(env("5", "1", "4")).is_err());
        assert!(Shard::from_slurm(env("x", "1", "4")).is_err());
    }

    /// The merge of any split is the bytes of the whole list's run: header, then the rows in
    /// the list's order, whatever the order of the parts.
    #[test]
    fn parts_of_any_split_merge_to_the_same_bytes() {
        let list = JobList::parse("# jobs\nj1\nj2\n\nj3\nj4\nj5\nj6\nj7\n").unwrap();
        assert_eq!(list.jobs.len(), 7);
        let whole = merge(&[("all".into(), part_of(&list, Shard::ALL))]).unwrap();
        assert_eq!(
            whole.text,
            "a,b\nj1,0\nj2,0\nj2,1\nj4,0\nj5,0\nj5,1\nj7,0\n"
        );
        for n in 2..=8 {
            let mut parts: Vec<(String, Part)> = (1..=n)
                .map(|i| {
                    let p = part_of(&list, Shard { index: i, count: n });
                    // Written and read back, as the files are.
                    (format!("p{i}"), Part::parse(&p.to_text()).unwrap())
                })
                .collect();
            parts.reverse();
            let m = merge(&parts).unwrap();
            assert_eq!(m.text, whole.text, "{n} shards");
            assert_eq!((m.jobs, m.shards), (7, n));
            assert!((m.seconds - 2.8).abs() < 1e-12 && m.slowest == (7, 0.7));
        }
    }

    #[test]
    fn a_part_reads_back_as_written() {
        let list = JobList::parse("x 1\ny 2\nz 3\n").unwrap();
        let p = part_of(&list, Shard { index: 1, count: 2 });
        let text = p.to_text();
        assert!(text.starts_with(PART_MAGIC));
        assert_eq!(Part::parse(&text).unwrap(), p);
        // Cut inside a job's rows, or a line of something else: refused with the line.
        let cut = text.trim_end().rsplit_once('\n').unwrap().0.to_string() + "\nR 3 z 3,0\n";
        assert!(matches!(Part::parse(&cut), Err(SweepError::BadPart { .. })));
        assert_eq!(Part::parse("a,b\n1,2\n"), Err(SweepError::NotAPart));
        let junk = format!("{text}hello\n");
        assert!(matches!(
            Part::parse(&junk),
            Err(SweepError::BadPart { .. })
        ));
    }

    #[test]
    fn parts_that_do_not_fit_together_are_refused() {
        let list = JobList::parse("a\nb\nc\nd\n").unwrap();
        let p = |i, n| part_of(&list, Shard { index: i, count: n });
        let named = |v: Vec<Part>| -> Vec<(String, Part)> {
            v.into_iter()
                .enumerate()
                .map(|(i, p)| (format!("p{}", i + 1), p))
                .collect()
        };
        let err = |v: Vec<Part>| merge(&named(v)).unwrap_err().to_string();
        assert!(err(vec![p(1, 2)]).contains("shard 2/2 is missing"));
        assert!(err(vec![p(1, 2), p(1, 2)]).contains("shard 1/2 is also p1"));
        assert!(err(vec![p(1, 2), p(2, 3)]).contains("a split into 3 shards"));
        let mut other = p(2, 2);
        other.list_crc ^= 1;
        assert!(err(vec![p(1, 2), other]).contains("a list of"));
        let mut other = p(2, 2);
        other.pam = "0.2.0".into();
        assert!(err(vec![p(1, 2), other]).contains("pam 0.2.0"));
        let mut lost = p(2, 2);
        lost.results.pop();
        assert!(err(vec![p(1, 2), lost]).contains("job 4 of shard 2/2 has no result"));
        let mut stray = p(2, 2);
        stray.results[0].job = 1;
        assert!(err(vec![p(1, 2), stray]).contains("job 1 is not shard 2/2's"));
        assert_eq!(merge(&[]), Err(SweepError::NoParts));
    }
}
