//! Lab recordings: validated by `calib::recordings`, stored all or nothing.

use super::{parse_json, Result, Service, ServiceError};
use crate::calib::recordings::Recording;
use serde_json::{json, Value};

impl Service {
    /// Stores recordings (read and validated by `calib::recordings`); an id
    /// stored already refuses the whole batch and stores nothing. Returns
    /// each stored recording's summary.
    pub async fn import_recordings(&self, recs: &[Recording]) -> Result<Vec<Value>> {
        let rows: Vec<(String, String, String)> = recs
            .iter()
            .map(|r| (r.id.clone(), r.kind().to_string(), r.to_value().to_string()))
            .collect();
        match self.store.insert_recordings(&rows).await? {
            Ok(()) => Ok(recs.iter().map(Recording::summary).collect()),
            Err(id) => Err(ServiceError::Conflict(format!(
                "a recording with id `{id}` is stored already (DELETE /api/v1/recordings/{id} first, or give it another id); nothing was stored"
            ))),
        }
    }

    /// A page of recording summaries, optionally of one kind.
    pub async fn list_recordings(
        &self,
        kind: Option<&str>,
        limit: i64,
        offset: i64,
    ) -> Result<(Vec<Value>, i64)> {
        let (rows, total) = self.store.list_recordings(kind, limit, offset).await?;
        let mut out = Vec::with_capacity(rows.len());
        for r in rows {
            let rec = stored(&r.body)?;
            let mut s = rec.summary();
            s["created_ms"] = json!(r.created_ms);
            out.push(s);
        }
        Ok((out, total))
    }

    /// One recording in its file format.
    pub async fn get_recording(&self, id: &str) -> Result<Value> {
        let r = self
            .store
            .get_recording(id)
            .await?
            .ok_or_else(|| ServiceError::NotFound(format!("recording {id}")))?;
        parse_json(&r.body)
    }

    pub async fn delete_recording(&self, id: &str) -> Result<()> {
        if self.store.delete_recording(id).await? {
            Ok(())
        } else {
            Err(ServiceError::NotFound(format!("recording {id}")))
        }
    }
}

fn stored(body: &str) -> Result<Recording> {
    let v: Value = parse_json(body)?;
    Recording::from_value(&v).map_err(|e| ServiceError::Internal(format!("stored recording: {e}")))
}
