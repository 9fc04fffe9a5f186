//! The job store (SQLite, one file): jobs with their spec, state, reason and progress; work units
//! (the actor slots of a job and its learner) with the lease holding each; leases; workers;
//! artifact references. Times are Unix milliseconds, so leases keep their meaning across a
//! restart of the coordinator. Every write is one transaction.

use prost::Message;
use rusqlite::{params, Connection, OptionalExtension};
use vms_proto::{Artifact, Job, JobKind, JobSpec, JobState, Progress, WorkAssignment, WorkerRole};

use crate::error::CoordinatorError;

pub fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0)
}

/// A random id with a prefix (`job-…`, `lease-…`, `worker-…`).
pub fn new_id(prefix: &str) -> String {
    format!("{prefix}-{:016x}", rand::random::<u64>())
}

pub struct Store {
    conn: Connection,
    path: String,
}

/// A unit to create with a job.
#[derive(Debug, Clone)]
pub struct UnitSpec {
    pub unit: u32,
    pub role: WorkerRole,
    pub num_envs: u32,
    pub seed: u64,
    pub motions: Vec<String>,
}

/// Counts of the store's rows for the metrics.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Census {
    /// (JobState as i32, number of jobs in it).
    pub jobs: Vec<(i32, i64)>,
    pub leases_active: i64,
    /// Leases that ran out without a heartbeat, ever (kept in the store across restarts).
    pub leases_expired: i64,
    /// Workers heard from (register, lease, heartbeat) recently.
    pub workers: i64,
}

/// Whether a lease is still good, and why not.
#[derive(Debug, Clone, PartialEq)]
pub enum LeaseCheck {
    Valid { job_id: String, role: WorkerRole },
    Invalid(String),
}

fn terminal(state: i32) -> bool {
    state == JobState::Succeeded as i32
        || state == JobState::Failed as i32
        || state == JobState::Cancelled as i32
}

impl Store {
    pub fn open(path: &str) -> Result<Store, CoordinatorError> {
        let err = |source| CoordinatorError::Store {
            path: path.to_string(),
            source,
        };
        let conn = Connection::open(path).map_err(err)?;
        conn.execute_batch(
            "PRAGMA journal_mode=WAL;
             PRAGMA synchronous=NORMAL;
             CREATE TABLE IF NOT EXISTS jobs (
                 id TEXT PRIMARY KEY, seq INTEGER NOT NULL, state INTEGER NOT NULL,
                 reason TEXT NOT NULL, spec BLOB NOT NULL, config_json TEXT NOT NULL,
                 progress BLOB NOT NULL, created INTEGER NOT NULL, updated INTEGER NOT NULL);
             CREATE TABLE IF NOT EXISTS units (
                 job_id TEXT NOT NULL, unit INTEGER NOT NULL, role INTEGER NOT NULL,
                 num_envs INTEGER NOT NULL, seed INTEGER NOT NULL, motions TEXT NOT NULL,
                 lease_id TEXT, PRIMARY KEY (job_id, role, unit));
             CREATE TABLE IF NOT EXISTS leases (
                 id TEXT PRIMARY KEY, job_id TEXT NOT NULL, unit INTEGER NOT NULL,
                 role INTEGER NOT NULL, worker_id TEXT NOT NULL, state TEXT NOT NULL,
                 expires INTEGER NOT NULL, issued INTEGER NOT NULL);
             CREATE TABLE IF NOT EXISTS workers (
                 id TEXT PRIMARY KEY, role INTEGER NOT NULL, host TEXT NOT NULL,
                 capacity INTEGER NOT NULL, last_seen INTEGER NOT NULL);
             CREATE TABLE IF NOT EXISTS unit_results (
                 job_id TEXT NOT NULL, unit INTEGER NOT NULL, success INTEGER NOT NULL,
                 message TEXT NOT NULL, PRIMARY KEY (job_id, unit));
             CREATE TABLE IF NOT EXISTS artifacts (
                 job_id TEXT NOT NULL, name TEXT NOT NULL, size INTEGER NOT NULL,
                 created INTEGER NOT NULL, PRIMARY KEY (job_id, name));",
        )
        .map_err(err)?;
        Ok(Store {
            conn,
            path: path.to_string(),
        })
    }

    fn err(&self, source: rusqlite::Error) -> CoordinatorError {
        CoordinatorError::Store {
            path: self.path.clone(),
            source,
        }
    }

    /// Stores a new queued job with its units; returns it.
    pub fn insert_job(
        &mut self,
        spec: &JobSpec,
        config_json: &str,
        total_iterations: u64,
        units: &[UnitSpec],
    ) -> Result<Job, CoordinatorError> {
        let id = new_id("job");
        let now = now_ms();
        let progress = Progress {
            total_iterations,
            ..Progress::default()
        };
        let path = self.path.clone();
        let mk = |source| CoordinatorError::Store {
            path: path.clone(),
            source,
        };
        let tx = self.conn.transaction().map_err(mk)?;
        let r = (|| {
            let seq: i64 = tx.query_row("SELECT COALESCE(MAX(seq), 0) + 1 FROM jobs", [], |r| {
                r.get(0)
            })?;
            tx.execute(
                "INSERT INTO jobs VALUES (?1, ?2, ?3, '', ?4, ?5, ?6, ?7, ?7)",
                params![
                    id,
                    seq,
                    JobState::Queued as i32,
                    spec.encode_to_vec(),
                    config_json,
                    progress.encode_to_vec(),
                    now
                ],
            )?;
            for u in units {
                tx.execute(
                    "INSERT INTO units VALUES (?1, ?2, ?3, ?4, ?5, ?6, NULL)",
                    params![
                        id,
                        u.unit,
                        u.role as i32,
                        u.num_envs,
                        u.seed as i64,
                        serde_json::to_string(&u.motions).expect("strings")
                    ],
                )?;
            }
            Ok(())
        })();
        r.map_err(mk)?;
        tx.commit().map_err(mk)?;
        self.job(&id)
    }

    fn row_to_job(&self, row: &rusqlite::Row) -> rusqlite::Result<Job> {
        let spec: Vec<u8> = row.get(4)?;
        let progress: Vec<u8> = row.get(6)?;
        Ok(Job {
            id: row.get(0)?,
            state: row.get(2)?,
            reason: row.get(3)?,
            spec: JobSpec::decode(spec.as_slice()).ok(),
            config_json: row.get(5)?,
            progress: Progress::decode(progress.as_slice()).ok(),
            created_unix_ms: row.get(7)?,
            updated_unix_ms: row.get(8)?,
            artifacts: Vec::new(),
        })
    }

    /// A job with its artifacts; NOT_FOUND when there is none.
    pub fn job(&self, id: &str) -> Result<Job, CoordinatorError> {
        let job = self
            .conn
            .query_row(
                "SELECT id, seq, state, reason, spec, config_json, progress, created, updated FROM jobs WHERE id = ?1",
                [id],
                |r| self.row_to_job(r),
            )
            .optional()
            .map_err(|e| self.err(e))?;
        let mut job = job.ok_or_else(|| CoordinatorError::NotFound(format!("no job `{id}`")))?;
        job.artifacts = self.artifacts(id)?;
        Ok(job)
    }

    pub fn jobs(&self) -> Result<Vec<Job>, CoordinatorError> {
        let mut st = self
            .conn
            .prepare("SELECT id, seq, state, reason, spec, config_json, progress, created, updated FROM jobs ORDER BY seq")
            .map_err(|e| self.err(e))?;
        let rows = st
            .query_map([], |r| self.row_to_job(r))
            .map_err(|e| self.err(e))?
            .collect::<rusqlite::Result<Vec<Job>>>()
            .map_err(|e| self.err(e))?;
        Ok(rows)
    }

    fn set_state(&self, id: &str, state: JobState, reason: &str) -> Result<(), CoordinatorError> {
        self.conn
            .execute(
                "UPDATE jobs SET state = ?2, reason = ?3, updated = ?4 WHERE id = ?1",
                params![id, state as i32, reason, now_ms()],
            )
            .map_err(|e| self.err(e))?;
        if terminal(state as i32) {
            let lease_state = if state == JobState::Cancelled {
                "cancelled"
            } else {
                "job ended"
            };
            self.conn
                .execute(
                    "UPDATE leases SET state = ?2 WHERE job_id = ?1 AND state = 'active'",
                    params![id, lease_state],
                )
                .map_err(|e| self.err(e))?;
            self.conn
                .execute("UPDATE units SET lease_id = NULL WHERE job_id = ?1", [id])
                .map_err(|e| self.err(e))?;
        }
        Ok(())
    }

    /// Cancels a job that has not ended (FAILED_PRECONDITION otherwise).
    pub fn cancel(&self, id: &str, reason: &str) -> Result<Job, CoordinatorError> {
        let job = self.job(id)?;
        if terminal(job.state) {
            return Err(CoordinatorError::Precondition(format!(
                "job `{id}` has already ended ({})",
                JobState::try_from(job.state)
                    .map(|s| s.as_str_name())
                    .unwrap_or("?")
            )));
        }
        self.set_state(id, JobState::Cancelled, reason)?;
        self.job(id)
    }

    pub fn register_worker(
        &self,
        id: &str,
        role: WorkerRole,
        host: &str,
        capacity: u32,
    ) -> Result<(), CoordinatorError> {
        self.conn
            .execute(
                "INSERT INTO workers VALUES (?1, ?2, ?3, ?4, ?5)
                 ON CONFLICT(id) DO UPDATE SET role = ?2, host = ?3, capacity = ?4, last_seen = ?5",
                params![id, role as i32, host, capacity, now_ms()],
            )
            .map_err(|e| self.err(e))?;
        Ok(())
    }

    pub fn worker_exists(&self, id: &str) -> Result<bool, CoordinatorError> {
        self.conn
            .query_row("SELECT 1 FROM workers WHERE id = ?1", [id], |_| Ok(()))
            .optional()
            .map(|x| x.is_some())
            .map_err(|e| self.err(e))
    }

    /// Marks active leases past their expiry as expired and frees their units; returns them.
    pub fn expire_leases(&self) -> Result<Vec<(String, String)>, CoordinatorError> {
        let now = now_ms();
        let mut st = self
            .conn
            .prepare("SELECT id, job_id FROM leases WHERE state = 'active' AND expires < ?1")
            .map_err(|e| self.err(e))?;
        let expired = st
            .query_map([now], |r| {
                Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?))
            })
            .map_err(|e| self.err(e))?
            .collect::<rusqlite::Result<Vec<_>>>()
            .map_err(|e| self.err(e))?;
        for (lease, _) in &expired {
            self.conn
                .execute("UPDATE leases SET state = 'expired' WHERE id = ?1", [lease])
                .map_err(|e| self.err(e))?;
            self.conn
                .execute(
                    "UPDATE units SET lease_id = NULL WHERE lease_id = ?1",
                    [lease],
                )
                .map_err(|e| self.err(e))?;
        }
        Ok(expired)
    }

    /// After a restart: every active lease gets a full TTL from now, so that workers which
    /// reconnect in time keep their work.
    pub fn extend_all_leases(&self, ttl_ms: i64) -> Result<usize, CoordinatorError> {
        self.conn
            .execute(
                "UPDATE leases SET expires = ?1 WHERE state = 'active'",
                [now_ms() + ttl_ms],
            )
            .map_err(|e| self.err(e))
    }

    /// Leases a free unit of the oldest unfinished job for this role, if any: one that fits the
    /// worker's env capacity (0 = any) and of a job the worker holds no other unit of.
    pub fn lease(
        &self,
        worker: &str,
        role: WorkerRole,
        ttl_ms: i64,
    ) -> Result<Option<WorkAssignment>, CoordinatorError> {
        // One lease of a job per worker: a worker that holds one gets no second unit of it.
        let found = self
            .conn
            .query_row(
                "SELECT u.job_id, u.unit, u.num_envs, u.seed, u.motions, j.config_json, j.spec,
                        (SELECT COUNT(*) FROM units v WHERE v.job_id = u.job_id AND v.role = ?5)
                 FROM units u JOIN jobs j ON j.id = u.job_id
                 WHERE u.role = ?2 AND u.lease_id IS NULL AND j.state IN (?3, ?4)
                   AND u.num_envs <= COALESCE((SELECT NULLIF(w.capacity, 0) FROM workers w WHERE w.id = ?1), u.num_envs)
                   AND NOT EXISTS (SELECT 1 FROM leases l WHERE l.job_id = u.job_id
                                   AND l.worker_id = ?1 AND l.state = 'active')
                 ORDER BY j.seq, u.unit LIMIT 1",
                params![
                    worker,
                    role as i32,
                    JobState::Queued as i32,
                    JobState::Running as i32,
                    WorkerRole::Actor as i32
                ],
                |r| {
                    Ok((
                        r.get::<_, String>(0)?,
                        r.get::<_, u32>(1)?,
                        r.get::<_, u32>(2)?,
                        r.get::<_, i64>(3)?,
                        r.get::<_, String>(4)?,
                        r.get::<_, String>(5)?,
                        r.get::<_, Vec<u8>>(6)?,
                        r.get::<_, u32>(7)?,
                    ))
                },
            )
            .optional()
            .map_err(|e| self.err(e))?;
        let Some((job_id, unit, num_envs, seed, motions, config_json, spec, units)) = found else {
            return Ok(None);
        };
        let spec = JobSpec::decode(spec.as_slice()).unwrap_or_default();
        let lease_id = new_id("lease");
        let now = now_ms();
        self.conn
            .execute(
                "INSERT INTO leases VALUES (?1, ?2, ?3, ?4, ?5, 'active', ?6, ?7)",
                params![
                    lease_id,
                    job_id,
                    unit,
                    role as i32,
                    worker,
                    now + ttl_ms,
                    now
                ],
            )
            .map_err(|e| self.err(e))?;
        self.conn
            .execute(
                "UPDATE units SET lease_id = ?1 WHERE job_id = ?2 AND role = ?3 AND unit = ?4",
                params![lease_id, job_id, role as i32, unit],
            )
            .map_err(|e| self.err(e))?;
        // A job runs from its learner's lease, or (evaluation, curation: actors only) from its
        // first actor's.
        let actors_only = JobKind::try_from(spec.kind).is_ok_and(JobKind::actors_only);
        if role == WorkerRole::Learner || actors_only {
            self.conn
                .execute(
                    "UPDATE jobs SET state = ?2, updated = ?3 WHERE id = ?1 AND state = ?4",
                    params![
                        job_id,
                        JobState::Running as i32,
                        now,
                        JobState::Queued as i32
                    ],
                )
                .map_err(|e| self.err(e))?;
        }
        Ok(Some(WorkAssignment {
            lease_id,
            job_id,
            kind: spec.kind,
            role: role as i32,
            unit,
            units,
            num_envs,
            seed: seed as u64,
            config_json,
            max_lag: spec.max_lag.max(0) as u32,
            lease_ttl_ms: ttl_ms,
            motions: serde_json::from_str(&motions).unwrap_or_default(),
        }))
    }

    /// Checks a lease and, when valid, extends it by `ttl_ms` (a heartbeat).
    pub fn renew(&self, lease: &str, ttl_ms: Option<i64>) -> Result<LeaseCheck, CoordinatorError> {
        let row = self
            .conn
            .query_row(
                "SELECT l.state, l.expires, l.job_id, l.role FROM leases l WHERE l.id = ?1",
                [lease],
                |r| {
                    Ok((
                        r.get::<_, String>(0)?,
                        r.get::<_, i64>(1)?,
                        r.get::<_, String>(2)?,
                        r.get::<_, i32>(3)?,
                    ))
                },
            )
            .optional()
            .map_err(|e| self.err(e))?;
        let Some((state, expires, job_id, role)) = row else {
            return Ok(LeaseCheck::Invalid("unknown lease".into()));
        };
        if state != "active" {
            return Ok(LeaseCheck::Invalid(state));
        }
        if expires < now_ms() {
            return Ok(LeaseCheck::Invalid("expired".into()));
        }
        if let Some(ttl) = ttl_ms {
            self.conn
                .execute(
                    "UPDATE leases SET expires = ?2 WHERE id = ?1",
                    params![lease, now_ms() + ttl],
                )
                .map_err(|e| self.err(e))?;
        }
        Ok(LeaseCheck::Valid {
            job_id,
            role: WorkerRole::try_from(role).unwrap_or(WorkerRole::Unspecified),
        })
    }

    pub fn touch_worker(&self, id: &str) -> Result<(), CoordinatorError> {
        self.conn
            .execute(
                "UPDATE workers SET last_seen = ?2 WHERE id = ?1",
                params![id, now_ms()],
            )
            .map_err(|e| self.err(e))?;
        Ok(())
    }

    pub fn set_progress(&self, job_id: &str, p: &Progress) -> Result<(), CoordinatorError> {
        self.conn
            .execute(
                "UPDATE jobs SET progress = ?2, updated = ?3 WHERE id = ?1",
                params![job_id, p.encode_to_vec(), now_ms()],
            )
            .map_err(|e| self.err(e))?;
        Ok(())
    }

    /// Ends a job from its learner's lease: succeeded, or failed with the message.
    pub fn complete(
        &self,
        job_id: &str,
        success: bool,
        message: &str,
    ) -> Result<(), CoordinatorError> {
        let state = if success {
            JobState::Succeeded
        } else {
            JobState::Failed
        };
        self.set_state(job_id, state, message)
    }

    /// Records the result of an actor unit of an actors-only job (evaluation, curation) from
    /// its lease, which ends (`done`; the unit is not leased again). Returns the job, the units
    /// finished so far and the job's actor units.
    pub fn finish_unit(
        &self,
        lease: &str,
        success: bool,
        message: &str,
    ) -> Result<(String, u32, u32), CoordinatorError> {
        let (job_id, unit): (String, u32) = self
            .conn
            .query_row(
                "SELECT job_id, unit FROM leases WHERE id = ?1",
                [lease],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .map_err(|e| self.err(e))?;
        self.conn
            .execute("UPDATE leases SET state = 'done' WHERE id = ?1", [lease])
            .map_err(|e| self.err(e))?;
        self.conn
            .execute(
                "INSERT OR REPLACE INTO unit_results VALUES (?1, ?2, ?3, ?4)",
                params![job_id, unit, success as i32, message],
            )
            .map_err(|e| self.err(e))?;
        let done: u32 = self
            .conn
            .query_row(
                "SELECT COUNT(*) FROM unit_results WHERE job_id = ?1",
                [&job_id],
                |r| r.get(0),
            )
            .map_err(|e| self.err(e))?;
        let total: u32 = self
            .conn
            .query_row(
                "SELECT COUNT(*) FROM units WHERE job_id = ?1 AND role = ?2",
                params![job_id, WorkerRole::Actor as i32],
                |r| r.get(0),
            )
            .map_err(|e| self.err(e))?;
        Ok((job_id, done, total))
    }

    pub fn put_artifact(
        &self,
        job_id: &str,
        name: &str,
        size: u64,
    ) -> Result<(), CoordinatorError> {
        self.conn
            .execute(
                "INSERT INTO artifacts VALUES (?1, ?2, ?3, ?4)
                 ON CONFLICT(job_id, name) DO UPDATE SET size = ?3, created = ?4",
                params![job_id, name, size as i64, now_ms()],
            )
            .map_err(|e| self.err(e))?;
        Ok(())
    }

    pub fn artifacts(&self, job_id: &str) -> Result<Vec<Artifact>, CoordinatorError> {
        let mut st = self
            .conn
            .prepare("SELECT name, size FROM artifacts WHERE job_id = ?1 ORDER BY created, name")
            .map_err(|e| self.err(e))?;
        let rows = st
            .query_map([job_id], |r| {
                Ok(Artifact {
                    job_id: job_id.to_string(),
                    name: r.get(0)?,
                    size: r.get::<_, i64>(1)? as u64,
                })
            })
            .map_err(|e| self.err(e))?
            .collect::<rusqlite::Result<Vec<_>>>()
            .map_err(|e| self.err(e))?;
        Ok(rows)
    }

    /// What the coordinator's metrics show, counted from the tables.
    pub fn census(&self, worker_seen_within_ms: i64) -> Result<Census, CoordinatorError> {
        let count = |sql: &str, p: &[&dyn rusqlite::ToSql]| -> Result<i64, CoordinatorError> {
            self.conn
                .query_row(sql, p, |r| r.get(0))
                .map_err(|e| self.err(e))
        };
        let mut jobs = Vec::new();
        {
            let mut st = self
                .conn
                .prepare("SELECT state, COUNT(*) FROM jobs GROUP BY state")
                .map_err(|e| self.err(e))?;
            let rows = st
                .query_map([], |r| Ok((r.get::<_, i32>(0)?, r.get::<_, i64>(1)?)))
                .map_err(|e| self.err(e))?;
            for r in rows {
                jobs.push(r.map_err(|e| self.err(e))?);
            }
        }
        Ok(Census {
            jobs,
            leases_active: count("SELECT COUNT(*) FROM leases WHERE state = 'active'", &[])?,
            leases_expired: count("SELECT COUNT(*) FROM leases WHERE state = 'expired'", &[])?,
            workers: count(
                "SELECT COUNT(*) FROM workers WHERE last_seen >= ?1",
                &[&(now_ms() - worker_seen_within_ms)],
            )?,
        })
    }

    /// Number of active leases (for logs).
    pub fn active_leases(&self) -> Result<i64, CoordinatorError> {
        self.conn
            .query_row(
                "SELECT COUNT(*) FROM leases WHERE state = 'active'",
                [],
                |r| r.get(0),
            )
            .map_err(|e| self.err(e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vms_proto::JobKind;

    fn units(n: u32, envs: u32) -> Vec<UnitSpec> {
        let mut v: Vec<UnitSpec> = (0..n)
            .map(|u| UnitSpec {
                unit: u,
                role: WorkerRole::Actor,
                num_envs: envs,
                seed: u as u64,
                motions: vec!["builtin:stand".into()],
            })
            .collect();
        v.push(UnitSpec {
            unit: 0,
            role: WorkerRole::Learner,
            num_envs: n * envs,
            seed: 0,
            motions: vec![],
        });
        v
    }

    #[test]
    fn leases_respect_capacity_and_one_unit_per_worker_expire_and_survive_a_reopen() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("jobs.db").to_string_lossy().to_string();
        let mut s = Store::open(&path).unwrap();
        let spec = JobSpec {
            kind: JobKind::TrainTeacher as i32,
            ..JobSpec::default()
        };
        let job = s.insert_job(&spec, "{}", 10, &units(2, 4)).unwrap();
        s.register_worker("small", WorkerRole::Actor, "h", 2)
            .unwrap();
        s.register_worker("a", WorkerRole::Actor, "h", 0).unwrap();
        s.register_worker("b", WorkerRole::Actor, "h", 4).unwrap();
        assert!(
            s.lease("small", WorkerRole::Actor, 60_000)
                .unwrap()
                .is_none(),
            "4 envs exceed a capacity of 2"
        );
        let la = s.lease("a", WorkerRole::Actor, 60_000).unwrap().unwrap();
        assert_eq!((la.unit, la.units, la.num_envs), (0, 2, 4));
        assert!(
            s.lease("a", WorkerRole::Actor, 60_000).unwrap().is_none(),
            "one unit of a job per worker"
        );
        // b's lease is issued already expired: the expiry frees unit 1 again.
        let lb = s.lease("b", WorkerRole::Actor, -1).unwrap().unwrap();
        assert_eq!(lb.unit, 1);
        let expired = s.expire_leases().unwrap();
        assert_eq!(expired, vec![(lb.lease_id.clone(), job.id.clone())]);
        assert_eq!(
            s.renew(&lb.lease_id, Some(1000)).unwrap(),
            LeaseCheck::Invalid("expired".into())
        );
        assert!(matches!(
            s.renew(&la.lease_id, Some(1000)).unwrap(),
            LeaseCheck::Valid { .. }
        ));
        drop(s);
        let s = Store::open(&path).unwrap();
        let j = s.job(&job.id).unwrap();
        assert_eq!(j.state, JobState::Queued as i32);
        let again = s.lease("b", WorkerRole::Actor, 60_000).unwrap().unwrap();
        assert_eq!(
            again.unit, 1,
            "the expired unit is leased again after a reopen"
        );
        s.cancel(&job.id, "test").unwrap();
        assert_eq!(
            s.renew(&la.lease_id, None).unwrap(),
            LeaseCheck::Invalid("cancelled".into())
        );
        assert!(matches!(
            s.cancel(&job.id, "again"),
            Err(CoordinatorError::Precondition(_))
        ));
    }
}
