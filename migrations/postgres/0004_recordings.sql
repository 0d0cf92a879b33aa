-- Lab recordings (`remora.recording/1`): one row per recording, the body in
-- its file format, validated on the way in. An import is one transaction:
-- a refused recording stores none of its batch.
CREATE TABLE recordings (
    id          TEXT PRIMARY KEY,
    kind        TEXT NOT NULL CHECK (kind IN ('bulk_density', 'drip_droop', 'rib_drop', 'pulloff')),
    body        TEXT NOT NULL,
    created_ms  BIGINT NOT NULL
);
CREATE INDEX recordings_kind ON recordings(kind);
