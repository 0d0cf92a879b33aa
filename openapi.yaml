openapi: 3.1.0
info:
  title: Remora study service
  version: 0.1.0
  description: |
    Designs and runs DEM studies: a study (scenario template, factors mapped onto
    dotted paths of the template, a design, responses, goals, fidelity) becomes one
    durable job per design point; when every point has succeeded the service fits
    the responses (the JSON of `remora fit --json`), finds the optimum and queues a
    confirmation run there.

    Errors are RFC 9457 problem details (`application/problem+json`) with `field`
    naming the offending JSON path, query parameter or header. Mutating requests
    need `Authorization: Bearer <token>` when the server runs with
    `REMORA_API_TOKEN`. POSTs honour `Idempotency-Key`.
servers:
  - url: http://127.0.0.1:8080
security:
  - {}
  - bearer: []
paths:
  /:
    get:
      summary: "The web dashboard (HTML; its scripts and styles are under /assets). It uses only this API."
      operationId: dashboard
      security: [{}]
      responses:
        "200":
          description: The dashboard page.
          content:
            text/html:
              schema: {type: string}
  /assets/{name}:
    parameters:
      - name: name
        in: path
        required: true
        schema: {type: string}
    get:
      summary: "One of the dashboard's files, embedded in the binary: app.js, app.css, plotly.min.js (Plotly.js 4.3.1, MIT), LICENSE-plotly.js.txt."
      operationId: dashboardAsset
      security: [{}]
      responses:
        "200":
          description: The file.
          content:
            text/javascript:
              schema: {type: string}
            text/css:
              schema: {type: string}
            text/plain:
              schema: {type: string}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/templates:
    get:
      summary: "Starting points for a new study: the example studies (examples/*.json) and every scenario kind's default spec."
      operationId: templates
      responses:
        "200":
          description: The templates.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Templates"}
  /api/v1/events:
    get:
      summary: "Server-sent events for lists: a `study` event (the study as GET /api/v1/studies/{id} gives it, without `runs`) each time a study changes: created, a run claimed, progressed or ended, cancelled, retried, its confirmation run queued. Fed by the server's in-process broadcast; the stream stays open."
      operationId: allEvents
      responses:
        "200":
          description: An event stream; each `data` is a StudyStatus without `runs`.
          content:
            text/event-stream:
              schema: {$ref: "#/components/schemas/StudyStatus"}
  /healthz:
    get:
      summary: Liveness (the process answers).
      operationId: healthz
      responses:
        "200":
          description: Alive.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
  /readyz:
    get:
      summary: Readiness (database reachable, workers started).
      operationId: readyz
      responses:
        "200":
          description: Ready.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
        "503": {$ref: "#/components/responses/Problem"}
  /metrics:
    get:
      summary: Prometheus text metrics (jobs by state, queue depth, DEM particle-steps/s, request latencies).
      operationId: metrics
      responses:
        "200":
          description: Prometheus exposition format 0.0.4.
          content:
            text/plain:
              schema: {type: string}
  /openapi.yaml:
    get:
      summary: This document.
      operationId: openapi
      responses:
        "200":
          description: OpenAPI 3.1 YAML.
          content:
            application/yaml:
              schema: {type: string}
  /api/v1/studies:
    post:
      summary: Create a study; one job is queued per design point.
      operationId: createStudy
      parameters:
        - $ref: "#/components/parameters/IdempotencyKey"
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/Study"}
      responses:
        "201":
          description: Created; `Location` is the study's URL.
          headers:
            Location: {schema: {type: string}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Created"}
          links:
            GetStudy:
              operationId: getStudy
              parameters: {id: "$response.body#/id"}
            GetStudySpec:
              operationId: getStudySpec
              parameters: {id: "$response.body#/id"}
            StudyRuns:
              operationId: listStudyRuns
              parameters: {id: "$response.body#/id"}
            StudyAnalysis:
              operationId: studyAnalysis
              parameters: {id: "$response.body#/id"}
            StudyOptimum:
              operationId: studyOptimum
              parameters: {id: "$response.body#/id"}
            StudyComparison:
              operationId: studyComparison
              parameters: {id: "$response.body#/id"}
            CancelStudy:
              operationId: cancelStudy
              parameters: {id: "$response.body#/id"}
            RetryStudy:
              operationId: retryStudy
              parameters: {id: "$response.body#/id"}
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Problem"}
        "413": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
        "429": {$ref: "#/components/responses/Problem"}
    get:
      summary: List studies, newest first, optionally filtered by status and name.
      operationId: listStudies
      parameters:
        - $ref: "#/components/parameters/Limit"
        - $ref: "#/components/parameters/Offset"
        - name: status
          in: query
          description: Only studies in this status.
          schema: {type: string, enum: [queued, running, succeeded, failed, cancelled]}
        - name: name
          in: query
          description: Only studies whose name contains this (case-insensitive).
          schema: {type: string}
      responses:
        "200":
          description: A page of studies (without their runs).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/StudyPage"}
        "400": {$ref: "#/components/responses/Problem"}
  /api/v1/studies/{id}:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: Status, progress and runs (factor values, status, progress, results).
      operationId: getStudy
      responses:
        "200":
          description: The study.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/StudyStatus"}
        "404": {$ref: "#/components/responses/Problem"}
    delete:
      summary: Cancel the study (its unfinished jobs stop within a second; a study whose runs all succeeded stays usable); records are kept, or with `purge=true` deleted.
      operationId: cancelStudy
      parameters:
        - name: purge
          in: query
          description: "true: delete the study, its runs, jobs and results outright (204)."
          schema: {type: boolean}
      responses:
        "200":
          description: The study after cancellation.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/StudyStatus"}
        "204":
          description: Purged.
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/studies/{id}/spec:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: The study's definition as stored (the posted JSON with defaults filled in), ready to post again.
      operationId: getStudySpec
      responses:
        "200":
          description: The study definition.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Study"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/studies/{id}/retry:
    parameters:
      - $ref: "#/components/parameters/Id"
    post:
      summary: Re-queue the study's failed runs (and its failed confirmation run) with fresh attempts; finished runs keep their results, cancelled ones stay cancelled.
      operationId: retryStudy
      responses:
        "200":
          description: The study with its failed runs queued again.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/StudyStatus"}
        "401": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
  /api/v1/studies/{id}/runs:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: The design points, paginated, in standard order.
      operationId: listStudyRuns
      parameters:
        - $ref: "#/components/parameters/Limit"
        - $ref: "#/components/parameters/Offset"
      responses:
        "200":
          description: A page of runs.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/RunPage"}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/studies/{id}/runs.csv:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: "The runs as CSV: Std, Run, Block, one column per factor, one per response (what `remora fit --data` reads)."
      operationId: exportRunsCsv
      responses:
        "200":
          description: CSV.
          content:
            text/csv:
              schema: {type: string}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/studies/{id}/events:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: "Server-sent events: `progress` whenever the study changes, `done` when it is finished. Each event's `id` tags the state it carries; reconnecting with `Last-Event-ID` skips that state."
      operationId: studyEvents
      parameters:
        - name: Last-Event-ID
          in: header
          description: The `id` of the last event received; the stream stays silent until the state differs from it.
          schema: {type: string}
      responses:
        "200":
          description: An event stream; each `data` is a StudyEvent.
          content:
            text/event-stream:
              schema: {$ref: "#/components/schemas/StudyEvent"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/studies/{id}/analysis:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: ANOVA and statistics of one response (the same JSON as `remora fit --json`).
      operationId: studyAnalysis
      parameters:
        - name: response
          in: query
          description: A response of the study (default the first).
          schema: {type: string}
        - name: model
          in: query
          description: Model to fit (default the study's `design.model`).
          schema: {type: string, enum: [mean, linear, 2fi, quadratic, cubic]}
        - name: reduce
          in: query
          description: Backward elimination with this alpha to exit (hierarchy kept).
          schema: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
        - name: partial
          in: query
          description: "true: analyse the runs that succeeded so far, whatever the study's state; the answer adds `partial: true`, `runs_used` and `runs_left_out` (standard orders). 409 while no run has succeeded."
          schema: {type: boolean}
      responses:
        "200":
          description: The analysis.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Analysis"}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
  /api/v1/studies/{id}/optimum:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: Ranked solutions with desirability over the goals that can take part, the goals left out and why, and the confirmation run at the best one. A study that succeeded always answers 200 (no solutions and a `reason` when no goal is left).
      operationId: studyOptimum
      responses:
        "200":
          description: The optimum.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Optimum"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
  /api/v1/studies/{id}/comparison:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: "The optimum against the baseline (default: the flat tape) over replicate seeds, as `remora compare` reports two sample sets: per response each arm's summary, the Welch test and interval of the difference, the optimum's improvement in % of the baseline's mean with Fieller's interval (signed by the goal), and the SD reduction. The runs are queued with the confirmation run; the statistics appear once every replicate has run. 409 until the study's design has run."
      operationId: studyComparison
      responses:
        "200":
          description: The comparison (status not_configured with a reason for a study that runs none).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Comparison"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
  /api/v1/studies/{id}/report:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: The study's text report, as `remora study run` prints it (each response's ANOVA, fit statistics and equations, or why there is none; the optimum; the confirmation run). The JSON views are `/analysis` and `/optimum`.
      operationId: studyReport
      responses:
        "200":
          description: The report.
          content:
            text/plain:
              schema: {type: string}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
  /api/v1/simulations:
    post:
      summary: 'Queue one scenario run (the body is a scenario spec, or {"scenario": spec}).'
      operationId: createSimulation
      parameters:
        - $ref: "#/components/parameters/IdempotencyKey"
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/ScenarioSpec"}
      responses:
        "201":
          description: Queued; `Location` is the job's URL.
          headers:
            Location: {schema: {type: string}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Created"}
          links:
            GetJob:
              operationId: getJob
              parameters: {id: "$response.body#/id"}
            JobResult:
              operationId: getJobResult
              parameters: {id: "$response.body#/id"}
            CancelJob:
              operationId: cancelJob
              parameters: {id: "$response.body#/id"}
            RetryJob:
              operationId: retryJob
              parameters: {id: "$response.body#/id"}
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Problem"}
        "413": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
        "429": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs:
    get:
      summary: List jobs, oldest first.
      operationId: listJobs
      parameters:
        - $ref: "#/components/parameters/Limit"
        - $ref: "#/components/parameters/Offset"
        - name: status
          in: query
          schema: {$ref: "#/components/schemas/State"}
        - name: study_id
          in: query
          schema: {type: string}
      responses:
        "200":
          description: A page of jobs.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/JobPage"}
        "400": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: One job (state, attempts, lease, progress, timings, error).
      operationId: getJob
      responses:
        "200":
          description: The job.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "404": {$ref: "#/components/responses/Problem"}
    delete:
      summary: Cancel a queued or running job (a running one stops within a second).
      operationId: cancelJob
      responses:
        "200":
          description: The job after cancellation.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}/retry:
    parameters:
      - $ref: "#/components/parameters/Id"
    post:
      summary: Re-queue a failed job with fresh attempts.
      operationId: retryJob
      responses:
        "200":
          description: The job, queued again.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}/spec:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: "The scenario spec the job runs (what `remora simulate` and `remora export lammps` take as SPEC.json)."
      operationId: getJobSpec
      responses:
        "200":
          description: The spec, with its `kind`.
          content:
            application/json:
              schema: {type: object, required: [kind], properties: {kind: {type: string}}}
        "401": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}/result:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: The job's SimResult (kind, scalars, series, manifest, performance).
      operationId: getJobResult
      responses:
        "200":
          description: The result.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/SimResult"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
    post:
      summary: "Store a run computed elsewhere as this queued simulate job's result (e.g. `remora export lammps`, LAMMPS, then `remora import lammps DIR --json`); the job succeeds and its study goes on (analysis, confirmation run) as if a worker had run it. The result must be of the job's own scenario: its `kind` and every value of the job's spec in its `manifest.spec`."
      operationId: submitJobResult
      requestBody:
        required: true
        content:
          application/json:
            schema:
              allOf:
                - $ref: "#/components/schemas/SimResult"
                - type: object
                  required: [kind, scalars, series, manifest, performance]
      responses:
        "200":
          description: The job, succeeded with the result.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
  /api/v1/diagnoses:
    post:
      summary: "Diagnose recordings (the discrepancy engine, as `remora diagnose`): where the simulation and the recordings differ, the left-out physics that explains it, and the fit before and after. One `diagnose` job on the worker pool (its base-model DEM runs, then the engine), with progress; the request is checked whole first (recordings read, runs planned within the job limits) and a refused one stores nothing."
      operationId: createDiagnosis
      parameters:
        - $ref: "#/components/parameters/IdempotencyKey"
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/DiagnosisRequest"}
      responses:
        "201":
          description: "Queued; `Location` is its URL."
          headers:
            Location: {schema: {type: string}}
          content:
            application/json:
              schema:
                type: object
                required: [id]
                properties:
                  id: {type: string}
          links:
            GetDiagnosis:
              operationId: getDiagnosis
              parameters: {id: "$response.body#/id"}
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
        "413": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
        "429": {$ref: "#/components/responses/Problem"}
  /api/v1/diagnoses/{id}:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: "A diagnosis: its job's status and progress, and once it succeeded the diagnosis (`remora diagnose --json`'s object: verdict, mismatch, missing_physics, confounded_with, calibrated_parameters, fit_before, fit_after, dem_runs, wall_s, ...)."
      operationId: getDiagnosis
      responses:
        "200":
          description: The diagnosis.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/DiagnosisJob"}
        "404": {$ref: "#/components/responses/Problem"}
    delete:
      summary: "Cancel a diagnosis (its job stops within a second); a finished one stays as it is."
      operationId: cancelDiagnosis
      responses:
        "200":
          description: The diagnosis after the cancel.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/DiagnosisJob"}
        "401": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/recordings:
    post:
      summary: "Import lab recordings (remora.recording/1): one recording, an array, or one CSV series in an envelope. Every field is validated first; a refused import (a bad field, an id given twice or stored already) stores nothing."
      operationId: createRecordings
      parameters:
        - $ref: "#/components/parameters/IdempotencyKey"
      requestBody:
        required: true
        content:
          application/json:
            schema:
              oneOf:
                - $ref: "#/components/schemas/Recording"
                - {type: array, minItems: 1, items: {$ref: "#/components/schemas/Recording"}}
                - $ref: "#/components/schemas/RecordingCsv"
      responses:
        "201":
          description: "Stored; `Location` is the recording's URL (one recording) or the listing (an array)."
          headers:
            Location: {schema: {type: string}}
          content:
            application/json:
              schema:
                type: object
                required: [recordings]
                properties:
                  recordings: {type: array, items: {$ref: "#/components/schemas/RecordingSummary"}}
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
        "413": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
    get:
      summary: List the stored recordings' summaries, oldest first.
      operationId: listRecordings
      parameters:
        - $ref: "#/components/parameters/Limit"
        - $ref: "#/components/parameters/Offset"
        - name: kind
          in: query
          schema: {type: string, enum: [bulk_density, drip_droop, rib_drop, pulloff]}
      responses:
        "200":
          description: A page of recording summaries.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/RecordingPage"}
        "400": {$ref: "#/components/responses/Problem"}
  /api/v1/recordings/{id}:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: One recording in its file format.
      operationId: getRecording
      responses:
        "200":
          description: The recording.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Recording"}
        "404": {$ref: "#/components/responses/Problem"}
    delete:
      summary: Delete a recording (204).
      operationId: deleteRecording
      responses:
        "204": {description: Deleted.}
        "401": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/calibrations:
    post:
      summary: "Start a calibration against recordings (a job with progress, like a study): the general form (free parameters named), or one of the paper's flows: adhesion (the JKR energies), radius (the bulk-density error per radius and the radius chosen), contacts (the drip-test verdict per substrate). The request is checked whole first; a refused one stores nothing. Its DEM runs are queued as ordinary jobs; a restarted server resumes it."
      operationId: createCalibration
      parameters:
        - $ref: "#/components/parameters/IdempotencyKey"
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/CalibrationRequest"}
      responses:
        "201":
          description: "Started; `Location` is its URL."
          headers:
            Location: {schema: {type: string}}
          content:
            application/json:
              schema:
                type: object
                required: [id]
                properties:
                  id: {type: string}
          links:
            GetCalibration:
              operationId: getCalibration
              parameters: {id: "$response.body#/id"}
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
        "413": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
        "429": {$ref: "#/components/responses/Problem"}
    get:
      summary: List calibrations, newest first (without their runs).
      operationId: listCalibrations
      parameters:
        - $ref: "#/components/parameters/Limit"
        - $ref: "#/components/parameters/Offset"
      responses:
        "200":
          description: A page of calibrations.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/CalibrationPage"}
        "400": {$ref: "#/components/responses/Problem"}
  /api/v1/calibrations/{id}:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: "A calibration: its status, progress (DEM runs told of those planned), its runs and their jobs, and once it has succeeded its report (the CLI's `remora calibrate ... --json` object)."
      operationId: getCalibration
      responses:
        "200":
          description: The calibration.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Calibration"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/calibrations/{id}/report:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: "The files of a succeeded calibration's report, as `remora calibrate ... --report DIR` writes them: `report.md` and its SVG plots (recorded against simulated at the estimate, the parameters' intervals; the radius flow's errors per radius; the contacts flow's differences per substrate)."
      operationId: calibrationReport
      responses:
        "200":
          description: The report's file names.
          content:
            application/json:
              schema:
                type: object
                required: [files]
                properties:
                  files: {type: array, items: {type: string}}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
  /api/v1/calibrations/{id}/report/{file}:
    parameters:
      - $ref: "#/components/parameters/Id"
      - name: file
        in: path
        required: true
        schema: {type: string}
    get:
      summary: "One file of a succeeded calibration's report: `report.md` (Markdown, its plots linked by name) or an SVG plot."
      operationId: calibrationReportFile
      responses:
        "200":
          description: The file.
          content:
            text/markdown:
              schema: {type: string}
            image/svg+xml:
              schema: {type: string}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  parameters:
    Id:
      name: id
      in: path
      required: true
      schema: {type: string}
    Limit:
      name: limit
      in: query
      schema: {type: integer, minimum: 1, maximum: 1000, default: 50}
    Offset:
      name: offset
      in: query
      schema: {type: integer, minimum: 0, default: 0}
    IdempotencyKey:
      name: Idempotency-Key
      in: header
      description: Replays the first answer for the same key and body; another body with the key is a 422.
      schema: {type: string, maxLength: 255}
  responses:
    Problem:
      description: RFC 9457 problem details.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
  schemas:
    Problem:
      type: object
      required: [type, title, status, detail]
      properties:
        type: {type: string, description: "urn:remora:problem:<slug>"}
        title: {type: string}
        status: {type: integer}
        detail: {type: string}
        field: {type: string, description: "The offending JSON path (factors[1].high), query parameter or header."}
    Health:
      type: object
      properties:
        status: {type: string}
    Created:
      type: object
      required: [id]
      properties:
        id: {type: string}
    State:
      type: string
      enum: [queued, running, succeeded, failed, cancelled]
    Study:
      type: object
      additionalProperties: false
      required: [name, factors, design, scenario, responses]
      properties:
        name: {type: string, minLength: 1}
        description: {type: string}
        factors:
          type: array
          minItems: 1
          maxItems: 7
          items: {$ref: "#/components/schemas/StudyFactor"}
        design: {$ref: "#/components/schemas/DesignSpec"}
        scenario: {$ref: "#/components/schemas/ScenarioSpec"}
        responses:
          type: array
          minItems: 1
          items: {type: string}
          description: Names of SimResult scalars (e.g. peak_force_n).
        goals:
          type: array
          items: {$ref: "#/components/schemas/GoalSpec"}
        fidelity: {type: string, enum: [quick, paper], default: quick}
        comparison: {$ref: "#/components/schemas/ComparisonSpec"}
    ComparisonSpec:
      type: object
      additionalProperties: false
      description: "The optimum against a baseline over replicate seeds (the paper's bionic-versus-original test). Queued with the confirmation run. Absent: 5 replicates against the scenario's default baseline (rib_drop: the flat tape), when it has one; other scenarios run none unless a baseline is named."
      properties:
        replicates: {type: integer, minimum: 0, maximum: 100, default: 5, description: "Runs per arm, each with its own placement seed; 0 turns the comparison off, otherwise at least 2."}
        level: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.95, description: "Confidence level of the intervals."}
        baseline:
          type: object
          additionalProperties: false
          required: [set]
          description: "The baseline arm: the optimum's scenario with these numbers written at their dotted paths (default for rib_drop: {name: 'flat tape (no ribs)', set: {ribs.longitudinal_frequency: 0, ribs.transverse_frequency: 0}})."
          properties:
            name: {type: string, default: baseline}
            set: {type: object, minProperties: 1, additionalProperties: {type: number}}
    StudyFactor:
      type: object
      additionalProperties: false
      required: [name, low, high, parameter]
      properties:
        name: {type: string}
        unit: {type: string}
        low: {type: number}
        high: {type: number}
        parameter: {type: string, description: "Dotted path into the scenario template, e.g. ribs.strip_depth_mm."}
    DesignSpec:
      type: object
      additionalProperties: false
      required: [type]
      properties:
        type: {type: string, enum: [bbd, ccd, factorial]}
        center_points: {type: integer, minimum: 0, maximum: 50, default: 3}
        seed: {type: integer, minimum: 0, description: "Randomises the run order; with replicate_seeds, also the seed every run's placement seed is drawn from (default: the template's seed, else 1)."}
        replicate_seeds: {type: boolean, default: true, description: "Each run places its paste with its own seed (written into its scenario's seed, drawn from the study's seed and its standard order), so centre points measure the DEM's placement noise and give pure error; false runs every point with the template's seed."}
        model:
          description: The model the design must support and the analysis fits.
          oneOf:
            - {type: string, enum: [mean, linear, 2fi, quadratic, cubic]}
            - type: object
              properties:
                terms: {type: array, items: {type: string}}
          default: quadratic
        alpha: {type: string, description: "CCD only: rotatable, face, inscribed or a number."}
        blocks: {type: boolean, default: false, description: "BBD only: orthogonal blocks (4-7 factors)."}
    GoalSpec:
      type: object
      additionalProperties: false
      required: [response, goal]
      properties:
        response: {type: string}
        goal: {type: string, enum: [maximize, minimize, target, in_range, none]}
        low: {type: number}
        high: {type: number}
        target: {type: number}
        weight_low: {type: number, default: 1}
        weight_high: {type: number, default: 1}
        importance: {type: integer, minimum: 1, maximum: 5, default: 3}
    # generated from the engine's scenario types (tests/api_openapi.rs; REMORA_BLESS=1 rewrites it)
    ContactModelSpec: {
        "additionalProperties": false,
        "description": "The sub-models of one material pair, by name; a family with parameters carries them in its variant. Recorded in every manifest.",
        "properties": {
          "damping": {
            "$ref": "#/components/schemas/DampingModel",
            "default": "edem_restitution"
          },
          "friction_load": {
            "$ref": "#/components/schemas/FrictionLoad",
            "default": "normal_plus2_pulloff",
            "description": "The normal load that caps friction and rolling resistance."
          },
          "jkr_break": {
            "$ref": "#/components/schemas/JkrBreak",
            "default": "force_minimum"
          },
          "neck": {
            "$ref": "#/components/schemas/NeckModel",
            "default": "none",
            "description": "How an adhesive contact's neck flows under a sustained pull."
          },
          "normal": {
            "$ref": "#/components/schemas/NormalModel",
            "default": "jkr"
          },
          "rolling": {
            "$ref": "#/components/schemas/RollingModel",
            "default": "constant_torque"
          },
          "rolling_damping_n_s_m": {
            "default": null,
            "deprecated": true,
            "description": "Deprecated: write `rolling: {\"type\": \"spring_dashpot\", \"damping_n_s_m\": ...}`.",
            "format": "double",
            "type": [
              "number",
              "null"
            ]
          },
          "rolling_stiffness_n_m": {
            "default": null,
            "deprecated": true,
            "description": "Deprecated: write `rolling: {\"type\": \"spring_dashpot\", \"stiffness_n_m\": ...}`.",
            "format": "double",
            "type": [
              "number",
              "null"
            ]
          },
          "tangential": {
            "$ref": "#/components/schemas/TangentialModel",
            "default": "mindlin"
          },
          "twisting": {
            "$ref": "#/components/schemas/TwistingModel",
            "default": "marshall",
            "description": "The torque about the contact normal."
          }
        },
        "type": "object"
      }
    DampingIntegration: {
        "description": "How the contact dashpots are integrated in time.",
        "oneOf": [
          {
            "const": "implicit",
            "description": "Backward Euler per contact, c/(1 + c·dt/m) (see `contact::damping::implicit`):\nstable at larger steps, the same as `explicit` as dt → 0.",
            "type": "string"
          },
          {
            "const": "explicit",
            "description": "EDEM's explicit damping force −c·v.",
            "type": "string"
          }
        ]
      }
    DampingModel: {
        "oneOf": [
          {
            "const": "edem_restitution",
            "description": "EDEM's Hertz–Mindlin restitution damping, normal and tangential.",
            "type": "string"
          },
          {
            "const": "none",
            "description": "No dissipation in the normal or tangential spring (energy tests).",
            "type": "string"
          }
        ]
      }
    Fidelity: {
        "description": "Fidelity preset: `quick` keeps every scenario under a minute on 2 cores.",
        "enum": [
          "quick",
          "paper"
        ],
        "type": "string"
      }
    Fill: {
        "description": "How a paste scenario puts its paste down before it settles (`fill` in\nevery paste scenario's spec).",
        "oneOf": [
          {
            "additionalProperties": false,
            "description": "Sites on a cubic lattice of pitch 2.1 r_max, jittered by 5 %, bottom\nlayers first (the default before 2026-12-18: a cohesive paste's\nsettled bed keeps much of the lattice).",
            "properties": {
              "type": {
                "const": "lattice",
                "type": "string"
              }
            },
            "required": [
              "type"
            ],
            "type": "object"
          },
          {
            "additionalProperties": false,
            "description": "A random loose column at rest of the given solid fraction that\ncollapses under gravity: the protocol of LAMMPS's\n`peers/lammps/bulk/gen_column.py` (random sequential addition, 5 % gap).",
            "properties": {
              "solid_fraction": {
                "format": "double",
                "type": "number"
              },
              "type": {
                "const": "loose_column",
                "type": "string"
              }
            },
            "required": [
              "type",
              "solid_fraction"
            ],
            "type": "object"
          },
          {
            "additionalProperties": false,
            "description": "EDEM's dynamic factory: the paste created over time at `rate_g_s`, at\nrandom free positions in a volume whose floor is `height_mm` above the\ntarget (the substrate's highest point; the beaker's rim), each particle\nmoving down at `speed_m_s`, until the dose is in (see `pour.rs`); a\nheap that comes within five radii of the factory's floor lifts it\n(a pour held over a growing heap).\nThe default (50 g/s, 20 mm, at rest), as the paper fills its beaker and\ndoses its plates with EDEM's particle factory.",
            "properties": {
              "height_mm": {
                "default": 20.0,
                "description": "Drop height: the factory's floor over the target (mm).",
                "format": "double",
                "type": "number"
              },
              "interval_ms": {
                "default": 2.0,
                "description": "Time between two batches (ms), EDEM's generation interval: a\nplacement detail that the result must not depend on.",
                "format": "double",
                "type": "number"
              },
              "max_attempts": {
                "default": 40,
                "description": "Random tries to place one particle before it waits for the next\nbatch (EDEM's \"max attempts to place particle\"): a placement detail.",
                "format": "uint32",
                "minimum": 0,
                "type": "integer"
              },
              "rate_g_s": {
                "default": 50.0,
                "description": "Mass rate (g/s).",
                "format": "double",
                "type": "number"
              },
              "speed_m_s": {
                "default": 0.0,
                "description": "Initial downward speed (m/s).",
                "format": "double",
                "type": "number"
              },
              "type": {
                "const": "factory",
                "type": "string"
              }
            },
            "required": [
              "type"
            ],
            "type": "object"
          }
        ]
      }
    FrictionLoad: {
        "description": "The normal load F_crit that caps friction (and rolling resistance).",
        "oneOf": [
          {
            "const": "normal_force",
            "description": "|F_n|, the total normal force (EDEM's Hertz–Mindlin).",
            "type": "string"
          },
          {
            "const": "normal_plus2_pulloff",
            "description": "|F_n,elastic + 2F_pulloff| with F_pulloff = 3πγR* (LAMMPS granular `jkr`):\nan adhesive contact at zero net load still resists sliding.",
            "type": "string"
          }
        ]
      }
    JkrBreak: {
        "description": "Where a JKR contact that is pulled apart lets go.",
        "oneOf": [
          {
            "const": "force_minimum",
            "description": "At the separation of the force minimum (load-controlled pull-off,\na³ = 9πγR*²/(4E*)): 13.28 µm for Table 1's paste pair. LAMMPS's `jkr`.",
            "type": "string"
          },
          {
            "const": "edem_eq3",
            "description": "EDEM's eq. 3, α_f = (3F_nc²/(16R*E*²))^(1/3) with F_nc = 3πγR*: the\ndisplacement-controlled limit (dδ/da = 0), 27.6 µm for the paste pair.",
            "type": "string"
          }
        ]
      }
    Material: {
        "additionalProperties": false,
        "properties": {
          "density_kg_m3": {
            "format": "double",
            "maximum": 30000.0,
            "minimum": 10.0,
            "type": "number"
          },
          "name": {
            "type": "string"
          },
          "poisson_ratio": {
            "format": "double",
            "type": "number"
          },
          "shear_modulus_pa": {
            "format": "double",
            "maximum": 1000000000000.0,
            "minimum": 1000.0,
            "type": "number"
          }
        },
        "required": [
          "name",
          "density_kg_m3",
          "poisson_ratio",
          "shear_modulus_pa"
        ],
        "type": "object"
      }
    MaterialSet: {
        "additionalProperties": false,
        "properties": {
          "default_model": {
            "$ref": "#/components/schemas/ContactModelSpec",
            "default": {
              "damping": "edem_restitution",
              "friction_load": "normal_plus2_pulloff",
              "jkr_break": "force_minimum",
              "normal": "jkr",
              "rolling": "constant_torque",
              "tangential": "mindlin",
              "twisting": "marshall"
            },
            "description": "Default contact sub-models for every pair that names none."
          },
          "interactions": {
            "items": {
              "$ref": "#/components/schemas/PairInteraction"
            },
            "type": "array"
          },
          "materials": {
            "items": {
              "$ref": "#/components/schemas/Material"
            },
            "type": "array"
          },
          "name": {
            "type": "string"
          }
        },
        "required": [
          "name",
          "materials",
          "interactions"
        ],
        "type": "object"
      }
    MaterialSetRef: {
        "anyOf": [
          {
            "type": "string"
          },
          {
            "$ref": "#/components/schemas/MaterialSet"
          }
        ],
        "description": "A material set named (built in) or given inline."
      }
    NeckModel: {
        "oneOf": [
          {
            "enum": [
              "none"
            ],
            "type": "string"
          },
          {
            "additionalProperties": false,
            "properties": {
              "type": {
                "enum": [
                  "none"
                ],
                "type": "string"
              }
            },
            "required": [
              "type"
            ],
            "type": "object"
          },
          {
            "additionalProperties": false,
            "properties": {
              "relaxation_time_s": {
                "exclusiveMinimum": 0,
                "type": "number"
              },
              "type": {
                "const": "viscous_creep"
              }
            },
            "required": [
              "type",
              "relaxation_time_s"
            ],
            "type": "object"
          }
        ]
      }
    NormalModel: {
        "oneOf": [
          {
            "const": "hertz",
            "description": "F = 4E*a³/(3R*), a = √(R*δ); touching only while δ > 0.",
            "type": "string"
          },
          {
            "const": "jkr",
            "description": "EDEM's JKR (eq. 6–7), contact radius from the exact quartic root.",
            "type": "string"
          }
        ]
      }
    PairInteraction: {
        "additionalProperties": false,
        "description": "Interaction parameters of one (unordered) material pair.",
        "properties": {
          "jkr_surface_energy_j_m2": {
            "description": "JKR surface energy γ (J/m²) in EDEM's convention: work of adhesion 2γ,\npull-off force 3πγR*. Zero switches adhesion off.",
            "format": "double",
            "maximum": 100.0,
            "minimum": 0.0,
            "type": "number"
          },
          "materials": {
            "items": {
              "type": "string"
            },
            "maxItems": 2,
            "minItems": 2,
            "type": "array"
          },
          "model": {
            "anyOf": [
              {
                "$ref": "#/components/schemas/ContactModelSpec"
              },
              {
                "type": "null"
              }
            ],
            "description": "Contact sub-models for this pair; `None` takes the set's default."
          },
          "restitution": {
            "format": "double",
            "maximum": 1.0,
            "minimum": 0.0,
            "type": "number"
          },
          "rolling_friction": {
            "format": "double",
            "maximum": 10.0,
            "minimum": 0.0,
            "type": "number"
          },
          "static_friction": {
            "format": "double",
            "maximum": 10.0,
            "minimum": 0.0,
            "type": "number"
          }
        },
        "required": [
          "materials",
          "restitution",
          "static_friction",
          "rolling_friction",
          "jkr_surface_energy_j_m2"
        ],
        "type": "object"
      }
    PlateSurface: {
        "oneOf": [
          {
            "enum": [
              "plate"
            ],
            "type": "string"
          },
          {
            "additionalProperties": false,
            "description": "A user's STL as the substrate: `path` (the CLI reads it) or `data_base64` (the file's bytes; the service reads no paths), in `units`. Placed with its footprint centred on the origin and its lowest point at z = 0, facing up.",
            "properties": {
              "data_base64": {
                "contentEncoding": "base64",
                "type": "string"
              },
              "path": {
                "type": "string"
              },
              "type": {
                "const": "stl"
              },
              "units": {
                "default": "mm",
                "enum": [
                  "mm",
                  "cm",
                  "m",
                  "in"
                ],
                "type": "string"
              }
            },
            "required": [
              "type"
            ],
            "type": "object"
          }
        ]
      }
    Press: {
        "additionalProperties": false,
        "description": "Pressing the settled paste before the turn (the paper presses the paste onto\nthe tape): a non-stick plate the size of the substrate comes down at\n`speed_m_s` to `to_mm` above the substrate's base (the plate's surface, the\ntape's groove bottom), holds `hold_s`, and is lifted clear at `lift_speed_m_s`.",
        "properties": {
          "hold_s": {
            "default": 0.05,
            "format": "double",
            "maximum": 3600.0,
            "minimum": 0.0,
            "type": "number"
          },
          "lift_speed_m_s": {
            "default": 0.5,
            "format": "double",
            "maximum": 10.0,
            "minimum": 1.0e-6,
            "type": "number"
          },
          "speed_m_s": {
            "default": 0.02,
            "format": "double",
            "maximum": 10.0,
            "minimum": 1.0e-6,
            "type": "number"
          },
          "to_mm": {
            "default": 3.0,
            "format": "double",
            "maximum": 1000.0,
            "minimum": 0.01,
            "type": "number"
          }
        },
        "type": "object"
      }
    PulloffGeometry: {
        "oneOf": [
          {
            "enum": [
              "sphere_pair",
              "sphere_wall"
            ],
            "type": "string"
          },
          {
            "const": "plates",
            "description": "Two `substrate` plates bonded by a paste layer, pulled apart (Figure 4d).",
            "type": "string"
          }
        ]
      }
    RibProfile: {
        "description": "Cross-section of a rib over one cell, 0 at the cell ends and 1 at its middle.",
        "oneOf": [
          {
            "const": "sinusoidal",
            "description": "`(1 − cos 2πs) / 2`: smooth crests and grooves.",
            "type": "string"
          },
          {
            "const": "triangular",
            "description": "A tent: straight flanks, sharp crest and groove.",
            "type": "string"
          },
          {
            "const": "rectangular",
            "description": "A flat crest of `crest_fraction` of the cell with raised-cosine flanks\n`rounding_mm` wide (a rectangle with rounded edges).",
            "type": "string"
          }
        ]
      }
    RibSpec: {
        "additionalProperties": false,
        "description": "The ribbed tape (all lengths in mm).",
        "properties": {
          "crest_fraction": {
            "default": 0.5,
            "description": "`rectangular` only: crest plateau as a fraction of the cell (0–1).",
            "format": "double",
            "type": "number"
          },
          "longitudinal_frequency": {
            "default": 2.0,
            "description": "Table 2 factor A (levels 1, 2, 3): longitudinal pleats across the width.",
            "format": "double",
            "type": "number"
          },
          "pleat_width_mm": {
            "default": 3.5,
            "description": "Base width of each longitudinal pleat, mm (at most its cell, W/A).",
            "format": "double",
            "maximum": 200.0,
            "minimum": 0.1,
            "type": "number"
          },
          "profile": {
            "$ref": "#/components/schemas/RibProfile",
            "default": "sinusoidal",
            "description": "Shape of lamellae and pleats."
          },
          "resolution_mm": {
            "default": 0.5,
            "description": "Mesh grid spacing, mm.",
            "format": "double",
            "type": "number"
          },
          "rib_height_mm": {
            "default": 1.2,
            "description": "Height of each longitudinal pleat, mm.",
            "format": "double",
            "maximum": 50.0,
            "minimum": 0.01,
            "type": "number"
          },
          "rounding_mm": {
            "default": 2.0,
            "description": "`rectangular` only: width of each rounded flank, mm (clamped to fit the cell).",
            "format": "double",
            "type": "number"
          },
          "smooth_fold_deg": {
            "default": 20.0,
            "description": "Concave folds between facets flatter than this (degrees) are treated as\nthe smooth surface they tessellate: one contact, not one per facet near\neach crease (see `TriMesh::with_smooth_folds`); 0 = exact polyhedron.",
            "format": "double",
            "type": "number"
          },
          "strip_depth_mm": {
            "default": 14.0,
            "description": "Table 2 factor B (levels 10, 14, 18): lamella crest-to-groove depth, mm.",
            "format": "double",
            "maximum": 1000.0,
            "minimum": 0.1,
            "type": "number"
          },
          "tape_mm": {
            "default": [
              200.0,
              200.0
            ],
            "description": "Tape length (x) and width (y), mm.",
            "items": {
              "format": "double",
              "maximum": 5000.0,
              "minimum": 1.0,
              "type": "number"
            },
            "maxItems": 2,
            "minItems": 2,
            "type": "array"
          },
          "transverse_frequency": {
            "default": 4.0,
            "description": "Table 2 factor C (levels 2, 4, 6): transverse lamellae along the length.",
            "format": "double",
            "type": "number"
          }
        },
        "type": "object"
      }
    RollingModel: {
        "oneOf": [
          {
            "enum": [
              "constant_torque",
              "spring_dashpot",
              "none"
            ],
            "type": "string"
          },
          {
            "additionalProperties": false,
            "properties": {
              "type": {
                "enum": [
                  "constant_torque",
                  "none"
                ],
                "type": "string"
              }
            },
            "required": [
              "type"
            ],
            "type": "object"
          },
          {
            "additionalProperties": false,
            "properties": {
              "damping_n_s_m": {
                "default": 0.08,
                "minimum": 0,
                "type": "number"
              },
              "stiffness_n_m": {
                "default": 1000.0,
                "minimum": 0,
                "type": "number"
              },
              "type": {
                "const": "spring_dashpot"
              }
            },
            "required": [
              "type"
            ],
            "type": "object"
          }
        ]
      }
    ScenarioSpec: {
        "description": "A scenario spec; `kind` selects the variant.",
        "oneOf": [
          {
            "additionalProperties": false,
            "properties": {
              "contact_model": {
                "anyOf": [
                  {
                    "$ref": "#/components/schemas/ContactModelSpec"
                  },
                  {
                    "type": "null"
                  }
                ],
                "description": "Contact sub-models for every pair (overrides the set's)."
              },
              "damping_integration": {
                "$ref": "#/components/schemas/DampingIntegration",
                "default": "implicit"
              },
              "fidelity": {
                "$ref": "#/components/schemas/Fidelity",
                "default": "quick"
              },
              "fill": {
                "$ref": "#/components/schemas/Fill",
                "default": {
                  "height_mm": 20.0,
                  "interval_ms": 2.0,
                  "max_attempts": 40,
                  "rate_g_s": 50.0,
                  "speed_m_s": 0.0,
                  "type": "factory"
                },
                "description": "How the paste is put down before it settles: the particle factory\n`{\"type\": \"factory\", \"rate_g_s\": 50, \"height_mm\": 20, \"speed_m_s\": 0}`\n(the default, as in every paste scenario since 2026-12-21; the lattice\nbefore), `{\"type\": \"loose_column\", \"solid_fraction\": 0.25}` or\n`{\"type\": \"lattice\"}`."
              },
              "geometry": {
                "$ref": "#/components/schemas/PulloffGeometry",
                "default": "sphere_pair"
              },
              "initial_gap_um": {
                "default": 2.0,
                "description": "Surface gap at the start (µm).",
                "format": "double",
                "maximum": 10000.0,
                "minimum": 0.0,
                "type": "number"
              },
              "kind": {
                "const": "pulloff",
                "type": "string"
              },
              "layer_mm": {
                "description": "`plates`: gap the upper plate presses the layer to (mm); default 85 % of\nthe settled paste's height.",
                "format": "double",
                "maximum": 1000.0,
                "minimum": 0.01,
                "type": [
                  "number",
                  "null"
                ]
              },
              "material_set": {
                "$ref": "#/components/schemas/MaterialSetRef",
                "default": "paper-table-1"
              },
              "particle_radius_mm": {
                "default": 0.8,
                "format": "double",
                "maximum": 20.0,
                "minimum": 0.01,
                "type": "number"
              },
              "paste_mass_g": {
                "description": "`plates`: paste between the plates (g); default by fidelity: paper 2, quick 0.6.",
                "format": "double",
                "maximum": 10000.0,
                "minimum": 0.001,
                "type": [
                  "number",
                  "null"
                ]
              },
              "plate_mm": {
                "default": [
                  20.0,
                  20.0
                ],
                "description": "`plates`: plate size (mm), both plates.",
                "items": {
                  "format": "double",
                  "maximum": 2000.0,
                  "minimum": 1.0,
                  "type": "number"
                },
                "maxItems": 2,
                "minItems": 2,
                "type": "array"
              },
              "preload_overlap_um": {
                "default": 40.0,
                "description": "Overlap reached on approach before retraction (µm).",
                "format": "double",
                "maximum": 10000.0,
                "minimum": 0.001,
                "type": "number"
              },
              "press_speed_m_s": {
                "default": 0.02,
                "description": "`plates`: speed of the upper plate while pressing (m/s).",
                "format": "double",
                "maximum": 10.0,
                "minimum": 1.0e-6,
                "type": "number"
              },
              "pull_mm": {
                "default": 10.0,
                "description": "`plates`: the longest pull of the upper plate (mm) at `speed_m_s`; the\npull ends earlier once the plates have parted (the upper plate has\ncarried only its hanging paste over 1 mm). Default 10 (a poured layer\ndraws out in strands over several mm; 1 before 2026-12-21).",
                "format": "double",
                "maximum": 1000.0,
                "minimum": 0.001,
                "type": "number"
              },
              "radius_spread": {
                "description": "`plates`: size distribution: radii spread uniformly over r(1 ± radius_spread)\n(0 = one size; at most 0.5); the time step follows the smallest.",
                "format": "double",
                "type": "number"
              },
              "seed": {
                "default": 0,
                "format": "uint64",
                "minimum": 0,
                "type": "integer"
              },
              "series_points": {
                "default": 2000,
                "description": "Points kept in each series.",
                "format": "uint",
                "minimum": 0,
                "type": "integer"
              },
              "settle_s": {
                "default": 0.3,
                "description": "`plates`: longest settle of the poured layer before pressing (s).",
                "format": "double",
                "maximum": 3600.0,
                "minimum": 0.001,
                "type": "number"
              },
              "speed_m_s": {
                "default": 0.0001,
                "description": "Separation speed of the two bodies (m/s): each sphere of a pair moves at half of it.",
                "format": "double",
                "maximum": 1.0,
                "minimum": 1.0e-9,
                "type": "number"
              },
              "substrate": {
                "default": "fiberboard_tape",
                "description": "Plate material for `sphere_wall` (`galvanized_steel` | `fiberboard_tape` | any in the set).",
                "type": "string"
              },
              "surface": {
                "$ref": "#/components/schemas/PlateSurface",
                "description": "`plates`: the lower plate, `\"plate\"` (the default, `plate_mm` of\n`substrate`) or a user's STL (`{\"type\": \"stl\", \"path\": ..., \"units\":\n\"mm\"}`); the upper plate is then flat and covers the mesh's footprint."
              },
              "time_step_fraction": {
                "default": 0.1,
                "format": "double",
                "maximum": 1.0,
                "minimum": 0.0001,
                "type": "number"
              }
            },
            "required": [
              "kind"
            ],
            "type": "object"
          },
          {
            "additionalProperties": false,
            "properties": {
              "contact_model": {
                "anyOf": [
                  {
                    "$ref": "#/components/schemas/ContactModelSpec"
                  },
                  {
                    "type": "null"
                  }
                ]
              },
              "creep_speedup": {
                "description": "Time rescaling of the hold (1: none): after the turn, each simulated\nsecond advances the rate-dependent contact families (the neck's\n`viscous_creep`, the tangential `maxwell_creep`) by this many\nseconds, and the hold runs `hold_s / creep_speedup` simulated\nseconds; `hold_s` and the residual-mass series stay in the\ncreep's time. Sound while τ / creep_speedup stays well above\nthe paste's inertial times (a drip's fall); the turn runs\nunscaled.",
                "format": "double",
                "type": "number"
              },
              "damping_integration": {
                "$ref": "#/components/schemas/DampingIntegration",
                "default": "implicit"
              },
              "fidelity": {
                "$ref": "#/components/schemas/Fidelity",
                "default": "quick"
              },
              "fill": {
                "$ref": "#/components/schemas/Fill",
                "default": {
                  "height_mm": 20.0,
                  "interval_ms": 2.0,
                  "max_attempts": 40,
                  "rate_g_s": 50.0,
                  "speed_m_s": 0.0,
                  "type": "factory"
                },
                "description": "How the paste is put down before it settles: the particle factory\n(the default: `{\"type\": \"factory\", \"rate_g_s\": 50, \"height_mm\": 20,\n\"speed_m_s\": 0}`), `{\"type\": \"loose_column\", \"solid_fraction\": 0.25}`\nor `{\"type\": \"lattice\"}`."
              },
              "hold_s": {
                "description": "Hold after the turn (s); default by fidelity: quick 5.0, paper 300.0.",
                "format": "double",
                "maximum": 3600.0,
                "minimum": 0.0,
                "type": [
                  "number",
                  "null"
                ]
              },
              "kind": {
                "const": "drip_droop",
                "type": "string"
              },
              "material_set": {
                "$ref": "#/components/schemas/MaterialSetRef",
                "default": "paper-table-1"
              },
              "particle_radius_mm": {
                "description": "Particle radius (mm); default by fidelity: quick 1.0, paper 0.8.",
                "format": "double",
                "maximum": 20.0,
                "minimum": 0.01,
                "type": [
                  "number",
                  "null"
                ]
              },
              "paste_mass_g": {
                "default": 2.0,
                "format": "double",
                "maximum": 10000.0,
                "minimum": 0.001,
                "type": "number"
              },
              "plate_mm": {
                "default": [
                  30.0,
                  30.0
                ],
                "items": {
                  "format": "double",
                  "maximum": 2000.0,
                  "minimum": 1.0,
                  "type": "number"
                },
                "maxItems": 2,
                "minItems": 2,
                "type": "array"
              },
              "press": {
                "anyOf": [
                  {
                    "$ref": "#/components/schemas/Press"
                  },
                  {
                    "type": "null"
                  }
                ],
                "description": "Press the settled paste with a non-stick plate before the turn (off by default)."
              },
              "radius_spread": {
                "description": "Size distribution: radii spread uniformly over r(1 ± radius_spread)\n(0 = one size; at most 0.5); the time step follows the smallest.",
                "format": "double",
                "type": "number"
              },
              "seed": {
                "default": 1,
                "format": "uint64",
                "minimum": 0,
                "type": "integer"
              },
              "settle_s": {
                "description": "Longest settle before the turn (s); default by fidelity: quick 0.3, paper 1.0.",
                "format": "double",
                "maximum": 3600.0,
                "minimum": 0.001,
                "type": [
                  "number",
                  "null"
                ]
              },
              "steady": {
                "$ref": "#/components/schemas/SteadyStop",
                "default": {
                  "full_hold": false,
                  "speed_m_s": 0.005,
                  "window_s": 0.25
                }
              },
              "substrate": {
                "default": "galvanized_steel",
                "description": "The substrate's material (`galvanized_steel` | `fiberboard_tape` | any in the set).",
                "type": "string"
              },
              "surface": {
                "$ref": "#/components/schemas/PlateSurface",
                "description": "`\"plate\"` (default) or a user's STL as the substrate."
              },
              "tilt_deg": {
                "default": 90.0,
                "description": "How far the vice turns the substrate about its x axis (°).",
                "format": "double",
                "type": "number"
              },
              "tilt_duration_s": {
                "default": 1.0,
                "description": "How long the turn takes (s).",
                "format": "double",
                "maximum": 600.0,
                "minimum": 0.001,
                "type": "number"
              },
              "time_step_fraction": {
                "default": 0.1,
                "format": "double",
                "maximum": 1.0,
                "minimum": 0.0001,
                "type": "number"
              }
            },
            "required": [
              "kind"
            ],
            "type": "object"
          },
          {
            "additionalProperties": false,
            "properties": {
              "contact_model": {
                "anyOf": [
                  {
                    "$ref": "#/components/schemas/ContactModelSpec"
                  },
                  {
                    "type": "null"
                  }
                ]
              },
              "creep_speedup": {
                "description": "Time rescaling of the hold (1: none): after the turn, each simulated\nsecond advances the rate-dependent contact families (the neck's\n`viscous_creep`, the tangential `maxwell_creep`) by this many\nseconds, and the hold runs `hold_s / creep_speedup` simulated\nseconds; `hold_s` and the residual-mass series stay in the\ncreep's time. Sound while τ / creep_speedup stays well above\nthe paste's inertial times (a drip's fall); the turn runs\nunscaled.",
                "format": "double",
                "type": "number"
              },
              "damping_integration": {
                "$ref": "#/components/schemas/DampingIntegration",
                "default": "implicit"
              },
              "fidelity": {
                "$ref": "#/components/schemas/Fidelity",
                "default": "quick"
              },
              "fill": {
                "$ref": "#/components/schemas/Fill",
                "default": {
                  "height_mm": 20.0,
                  "interval_ms": 2.0,
                  "max_attempts": 40,
                  "rate_g_s": 50.0,
                  "speed_m_s": 0.0,
                  "type": "factory"
                },
                "description": "How the paste is put down before it settles: the particle factory\n(the default: `{\"type\": \"factory\", \"rate_g_s\": 50, \"height_mm\": 20,\n\"speed_m_s\": 0}`), `{\"type\": \"loose_column\", \"solid_fraction\": 0.25}`\nor `{\"type\": \"lattice\"}`."
              },
              "hold_s": {
                "description": "Hold after the turn (s); default by fidelity: quick 5.0, paper 180.0.",
                "format": "double",
                "maximum": 3600.0,
                "minimum": 0.0,
                "type": [
                  "number",
                  "null"
                ]
              },
              "kind": {
                "const": "rib_drop",
                "type": "string"
              },
              "map_cells": {
                "default": [
                  10,
                  10
                ],
                "description": "Cells of the thickness map along x and y.",
                "items": {
                  "format": "uint",
                  "minimum": 0,
                  "type": "integer"
                },
                "maxItems": 2,
                "minItems": 2,
                "type": "array"
              },
              "material_set": {
                "$ref": "#/components/schemas/MaterialSetRef",
                "default": "paper-table-1"
              },
              "particle_radius_mm": {
                "description": "Particle radius (mm); default by fidelity: quick 1.5, paper 0.8.",
                "format": "double",
                "maximum": 20.0,
                "minimum": 0.01,
                "type": [
                  "number",
                  "null"
                ]
              },
              "paste_mass_g": {
                "description": "Paste mass (g); default by fidelity: paper 50, quick 50 scaled to the tape area.",
                "format": "double",
                "maximum": 10000.0,
                "minimum": 0.001,
                "type": [
                  "number",
                  "null"
                ]
              },
              "press": {
                "anyOf": [
                  {
                    "$ref": "#/components/schemas/Press"
                  },
                  {
                    "type": "null"
                  }
                ],
                "description": "Press the settled paste with a non-stick plate before the turn (off by default)."
              },
              "radius_spread": {
                "description": "Size distribution: radii spread uniformly over r(1 ± radius_spread)\n(0 = one size; at most 0.5); the time step follows the smallest.",
                "format": "double",
                "type": "number"
              },
              "ribs": {
                "$ref": "#/components/schemas/RibSpec",
                "default": {
                  "crest_fraction": 0.5,
                  "longitudinal_frequency": 2.0,
                  "pleat_width_mm": 3.5,
                  "profile": "sinusoidal",
                  "resolution_mm": 1.0,
                  "rib_height_mm": 1.2,
                  "rounding_mm": 2.0,
                  "smooth_fold_deg": 20.0,
                  "strip_depth_mm": 14.0,
                  "tape_mm": [
                    200.0,
                    200.0
                  ],
                  "transverse_frequency": 4.0
                },
                "description": "The rib geometry (Table 2's factors and the profile; see docs/ribbed-tape.md)."
              },
              "seed": {
                "default": 1,
                "format": "uint64",
                "minimum": 0,
                "type": "integer"
              },
              "settle_s": {
                "description": "Longest settle before the turn (s); default by fidelity: quick 0.4, paper 1.0.",
                "format": "double",
                "maximum": 3600.0,
                "minimum": 0.001,
                "type": [
                  "number",
                  "null"
                ]
              },
              "steady": {
                "$ref": "#/components/schemas/SteadyStop",
                "default": {
                  "full_hold": false,
                  "speed_m_s": 0.005,
                  "window_s": 0.25
                }
              },
              "substrate": {
                "default": "fiberboard_tape",
                "description": "The substrate's material (`galvanized_steel` | `fiberboard_tape` | any in the set).",
                "type": "string"
              },
              "surface": {
                "$ref": "#/components/schemas/TapeSurface",
                "default": "analytic",
                "description": "`analytic` (default) or `mesh`."
              },
              "tape_mm": {
                "default": [
                  200.0,
                  200.0
                ],
                "description": "Tape size (mm): the rib pattern is laid out over it (Table 2's frequencies count over it).",
                "items": {
                  "format": "double",
                  "maximum": 5000.0,
                  "minimum": 1.0,
                  "type": "number"
                },
                "maxItems": 2,
                "minItems": 2,
                "type": "array"
              },
              "tilt_deg": {
                "default": 180.0,
                "description": "How far the vice turns the substrate about its x axis (°).",
                "format": "double",
                "type": "number"
              },
              "tilt_duration_s": {
                "default": 1.0,
                "description": "How long the turn takes (s).",
                "format": "double",
                "maximum": 600.0,
                "minimum": 0.001,
                "type": "number"
              },
              "time_step_fraction": {
                "default": 0.1,
                "format": "double",
                "maximum": 1.0,
                "minimum": 0.0001,
                "type": "number"
              },
              "window_mm": {
                "description": "The simulated central window of the tape (mm), the same ribs, less tape;\ndefault by fidelity: paper the whole tape, quick [50, 200]: a strip\nalong the lamellae's direction across the whole width, so every\nlongitudinal pleat is in it. (A central 100 × 100 window holds only the\ncentral pleat for both 1 and 3 pleats: those two levels were the same\nsimulation.)",
                "items": {
                  "format": "double",
                  "maximum": 5000.0,
                  "minimum": 1.0,
                  "type": "number"
                },
                "maxItems": 2,
                "minItems": 2,
                "type": [
                  "array",
                  "null"
                ]
              }
            },
            "required": [
              "kind"
            ],
            "type": "object"
          },
          {
            "additionalProperties": false,
            "properties": {
              "beaker_material": {
                "default": "galvanized_steel",
                "description": "Beaker wall material.",
                "type": "string"
              },
              "beaker_ml": {
                "default": 50.0,
                "format": "double",
                "maximum": 5000.0,
                "minimum": 1.0,
                "type": "number"
              },
              "contact_model": {
                "anyOf": [
                  {
                    "$ref": "#/components/schemas/ContactModelSpec"
                  },
                  {
                    "type": "null"
                  }
                ]
              },
              "damping_integration": {
                "$ref": "#/components/schemas/DampingIntegration",
                "default": "implicit"
              },
              "fidelity": {
                "$ref": "#/components/schemas/Fidelity",
                "default": "quick"
              },
              "fill": {
                "$ref": "#/components/schemas/Fill",
                "default": {
                  "height_mm": 20.0,
                  "interval_ms": 2.0,
                  "max_attempts": 40,
                  "rate_g_s": 50.0,
                  "speed_m_s": 0.0,
                  "type": "factory"
                },
                "description": "How the paste is put down before it settles: the particle factory\n(the default: `{\"type\": \"factory\", \"rate_g_s\": 50, \"height_mm\": 20,\n\"speed_m_s\": 0}`), `{\"type\": \"loose_column\", \"solid_fraction\": 0.25}`\nor `{\"type\": \"lattice\"}`."
              },
              "kind": {
                "const": "bulk_density",
                "type": "string"
              },
              "material_set": {
                "$ref": "#/components/schemas/MaterialSetRef",
                "default": "paper-table-1"
              },
              "particle_radius_mm": {
                "description": "Particle radius (mm); default by fidelity: paper 0.8, quick 1.5.",
                "format": "double",
                "maximum": 20.0,
                "minimum": 0.01,
                "type": [
                  "number",
                  "null"
                ]
              },
              "paste_mass_g": {
                "description": "Paste poured in (g); default by fidelity: paper 50, quick 20.",
                "format": "double",
                "maximum": 10000.0,
                "minimum": 0.001,
                "type": [
                  "number",
                  "null"
                ]
              },
              "radius_spread": {
                "description": "Size distribution: radii spread uniformly over r(1 ± radius_spread)\n(0 = one size; at most 0.5); the time step follows the smallest.",
                "format": "double",
                "type": "number"
              },
              "seed": {
                "default": 1,
                "format": "uint64",
                "minimum": 0,
                "type": "integer"
              },
              "settle_s": {
                "default": 1.0,
                "description": "Longest settling time (s); it ends earlier once nothing moves faster than 5 mm/s.",
                "format": "double",
                "maximum": 3600.0,
                "minimum": 0.001,
                "type": "number"
              },
              "time_step_fraction": {
                "default": 0.1,
                "format": "double",
                "maximum": 1.0,
                "minimum": 0.0001,
                "type": "number"
              }
            },
            "required": [
              "kind"
            ],
            "type": "object"
          }
        ]
      }
    SteadyStop: {
        "additionalProperties": false,
        "description": "Hold and early-stop settings.",
        "properties": {
          "full_hold": {
            "default": false,
            "description": "Run the whole hold even when the bed is at rest.",
            "type": "boolean"
          },
          "speed_m_s": {
            "default": 0.005,
            "description": "The bed is at rest when no particle moves faster than this (m/s) ...",
            "format": "double",
            "maximum": 1.0,
            "minimum": 1.0e-6,
            "type": "number"
          },
          "window_s": {
            "default": 0.25,
            "description": "... and nothing detached, for this long (s).",
            "format": "double",
            "maximum": 60.0,
            "minimum": 0.001,
            "type": "number"
          }
        },
        "type": "object"
      }
    TangentialModel: {
        "oneOf": [
          {
            "enum": [
              "mindlin",
              "none"
            ],
            "type": "string"
          },
          {
            "additionalProperties": false,
            "properties": {
              "type": {
                "enum": [
                  "mindlin",
                  "none"
                ],
                "type": "string"
              }
            },
            "required": [
              "type"
            ],
            "type": "object"
          },
          {
            "additionalProperties": false,
            "properties": {
              "relaxation_time_s": {
                "exclusiveMinimum": 0,
                "type": "number"
              },
              "type": {
                "const": "maxwell_creep"
              }
            },
            "required": [
              "type",
              "relaxation_time_s"
            ],
            "type": "object"
          }
        ]
      }
    TapeSurface: {
        "oneOf": [
          {
            "enum": [
              "analytic",
              "mesh"
            ],
            "type": "string"
          },
          {
            "additionalProperties": false,
            "description": "A user's STL as the substrate: `path` (the CLI reads it) or `data_base64` (the file's bytes; the service reads no paths), in `units`. Placed with its footprint centred on the origin and its lowest point at z = 0, facing up.",
            "properties": {
              "data_base64": {
                "contentEncoding": "base64",
                "type": "string"
              },
              "path": {
                "type": "string"
              },
              "type": {
                "const": "stl"
              },
              "units": {
                "default": "mm",
                "enum": [
                  "mm",
                  "cm",
                  "m",
                  "in"
                ],
                "type": "string"
              }
            },
            "required": [
              "type"
            ],
            "type": "object"
          }
        ]
      }
    TwistingModel: {
        "oneOf": [
          {
            "const": "marshall",
            "description": "Marshall's twisting spring–dashpot–slider (LAMMPS `twisting marshall`),\nits coefficients from the tangential family.",
            "type": "string"
          },
          {
            "const": "none",
            "description": "No twisting resistance.",
            "type": "string"
          }
        ]
      }
    # end of the generated scenario schemas
    Run:
      type: object
      properties:
        id: {type: string}
        std_order: {type: integer}
        run_order: {type: integer}
        block: {type: integer}
        factors: {type: object, additionalProperties: {type: number}}
        status: {$ref: "#/components/schemas/State"}
        progress: {type: number, minimum: 0, maximum: 1}
        attempts: {type: integer}
        error: {type: [string, "null"]}
        job_id: {type: string}
        seed: {type: [integer, "null"], minimum: 0, description: "The placement seed the run's scenario ran with (its own per run unless design.replicate_seeds is false)."}
        results: {type: [object, "null"], additionalProperties: {type: number}}
    StudyStatus:
      type: object
      properties:
        id: {type: string}
        name: {type: string}
        status: {$ref: "#/components/schemas/State"}
        progress: {type: number, minimum: 0, maximum: 1}
        created_ms: {type: integer}
        counts: {type: object, additionalProperties: {type: integer}}
        responses: {type: array, items: {type: string}}
        confirmation_job_id: {type: [string, "null"]}
        runs:
          type: array
          items: {$ref: "#/components/schemas/Run"}
    StudyEvent:
      type: object
      properties:
        id: {type: string}
        status: {$ref: "#/components/schemas/State"}
        progress: {type: number}
        counts: {type: object, additionalProperties: {type: integer}}
        confirmation_job_id: {type: [string, "null"]}
        runs:
          type: array
          items:
            type: object
            properties:
              std_order: {type: integer}
              status: {$ref: "#/components/schemas/State"}
              progress: {type: number}
    Page:
      type: object
      properties:
        limit: {type: integer}
        offset: {type: integer}
        total: {type: integer}
        next: {type: [string, "null"], description: URL of the next page.}
    StudyPage:
      allOf:
        - $ref: "#/components/schemas/Page"
        - type: object
          properties:
            items: {type: array, items: {$ref: "#/components/schemas/StudyStatus"}}
    RunPage:
      allOf:
        - $ref: "#/components/schemas/Page"
        - type: object
          properties:
            items: {type: array, items: {$ref: "#/components/schemas/Run"}}
    JobPage:
      allOf:
        - $ref: "#/components/schemas/Page"
        - type: object
          properties:
            items: {type: array, items: {$ref: "#/components/schemas/Job"}}
    CalibrationRequest:
      type: object
      required: [recordings]
      additionalProperties: false
      properties:
        flow: {type: string, enum: [general, adhesion, radius, contacts], default: general}
        recordings:
          type: array
          minItems: 1
          description: "Stored recordings by id, or recordings in their format."
          items:
            oneOf:
              - {type: string}
              - $ref: "#/components/schemas/Recording"
        free: {type: array, items: {type: string}, description: "general, adhesion: NAME=LOW:HIGH (adhesion: default the paste-paste and paste-substrate JKR energies, 1/4 to 4x Table 1)."}
        priors: {type: array, items: {type: string}, description: "NAME=lognormal:MEDIAN:CV or NAME=uniform."}
        budget_runs: {type: [integer, "null"], minimum: 1, maximum: 2000}
        beds: {type: [integer, "null"], minimum: 0, maximum: 50, description: "general, adhesion: shared settled beds per scenario the exploring runs branch from, each settled once (a settle_only job, listed in runs under the key bed.SCENARIO.K) with every free parameter at its prior's median; default 0, every run settles its own. Refused (422, field beds) where a free parameter is set before the bed settles (the particle radius) or a scenario has no settled bed (a sphere pull-off)."}
        seed: {type: integer, minimum: 0, default: 1}
        radii_mm: {type: array, maxItems: 50, items: {type: number, exclusiveMinimum: 0}, description: "radius: the candidate radii (default 0.6, 0.8, 1.0, 1.2, 1.5)."}
        replicates: {type: integer, minimum: 1, maximum: 100, default: 3}
        tolerance_pct: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 100, default: 5}
        set: {type: object, additionalProperties: {type: number}, description: "contacts: parameters set on every run (NAME: value)."}
    DiagnosisRequest:
      type: object
      required: [recordings]
      additionalProperties: false
      properties:
        recordings:
          type: array
          minItems: 1
          description: "Stored recordings by id, or recordings in their format: turn tests (drip_droop, rib_drop) with a residual_mass_g series of 20 readings or more."
          items:
            oneOf:
              - {type: string}
              - $ref: "#/components/schemas/Recording"
        model: {type: [object, "null"], description: "The base model: scenario keys put on every recording's scenario (material_set, materials, contact_model, fidelity, ...). Default the recordings' own."}
        budget_runs: {type: integer, minimum: 1, maximum: 2000, default: 150, description: "DEM runs at most: one base run per distinct scenario, and one per base JKR energy at a quarter of it when the budget allows three per scenario."}
        bootstrap: {type: integer, minimum: 19, maximum: 5000, default: 199}
        alpha: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.5, default: 0.05}
        seed: {type: integer, minimum: 0, default: 1}
        share_noise: {type: boolean, default: false, description: "One slow noise (AR(1) SD and correlation time) shared by the recordings, as of one load cell, the white SD each recording's own, unless a likelihood ratio over the recordings rejects it at 1 %; the diagnosis's noise_sharing says what was decided. As remora diagnose --share-noise."}
    DiagnosisJob:
      type: object
      required: [id, status, progress, attempts, created_ms, diagnosis]
      properties:
        id: {type: string}
        status: {type: string, enum: [queued, running, succeeded, failed, cancelled]}
        progress: {type: number, minimum: 0, maximum: 1}
        attempts: {type: integer}
        error: {type: [string, "null"]}
        created_ms: {type: integer}
        started_ms: {type: [integer, "null"]}
        finished_ms: {type: [integer, "null"]}
        runs:
          description: "Its DEM runs, each a simulate job of its own on any worker (GET /api/v1/jobs/{id}); the diagnose job waits for them, then runs the engine on their results. null for a diagnosis that runs them itself."
          oneOf:
            - {type: "null"}
            - type: object
              required: [total, queued, running, succeeded, failed, cancelled, job_ids]
              properties:
                total: {type: integer}
                queued: {type: integer}
                running: {type: integer}
                succeeded: {type: integer}
                failed: {type: integer}
                cancelled: {type: integer}
                job_ids: {type: array, items: {type: string}}
        diagnosis:
          description: "null until the job succeeded; then remora diagnose --json's object."
          oneOf:
            - {type: "null"}
            - type: object
              required: [verdict, mismatch, missing_physics, confounded_with, calibrated_parameters, fit_before, fit_after, dem_runs, wall_s]
              properties:
                verdict: {type: string, enum: [no_mismatch, identified, unexplained, not_identifiable]}
                mismatch: {type: object}
                missing_physics: {type: array, items: {type: object}}
                confounded_with: {type: array, items: {type: string}}
                calibrated_parameters: {type: object}
                fit_before: {type: object}
                fit_after: {type: object}
                dem_runs: {type: integer}
                wall_s: {type: number}
                noise_sharing:
                  type: object
                  description: "Whether the recordings' slow noise was fitted shared (share_noise), and the likelihood ratio that decided: 2 (REML cost shared - sum of each's own) on df = 2 (k - 1); shared false with lrt 0, df 0, p_value 1 when it was not asked for or there is one recording."
                  required: [shared, lrt, df, p_value]
                  properties:
                    shared: {type: boolean}
                    lrt: {type: number}
                    df: {type: integer}
                    p_value: {type: number}
                augmented_model:
                  type: object
                  description: "The model the diagnosis leaves (remora diagnose --save-model): `model`, a JSON object of scenario keys (the material set inline with the recalibrated JKR energies; with an improving dem_refit, the paste's creep in contact_model and its creep_speedup); `written` (parameter -> value); `not_written` [{name, reason}]: what it leaves out and why. Absent when the recordings differ in their model keys."
                  properties:
                    model: {type: object}
                    written: {type: object, additionalProperties: {type: number}}
                    not_written:
                      type: array
                      items:
                        type: object
                        properties:
                          name: {type: string}
                          reason: {type: string}
                dem_refit:
                  type: object
                  description: "Present when the diagnosis names viscous_creep or bond_rupture and the budget leaves the runs (19 per distinct scenario): their DEM counterpart, the paste's creep (neck viscous_creep + tangential maxwell_creep, one relaxation_time_s), fitted by time-rescaled DEM runs run by the diagnose job itself."
                  properties:
                    explains: {type: array, items: {type: string}}
                    family: {type: string}
                    parameters: {type: object, additionalProperties: {type: number}}
                    interval90: {type: object, additionalProperties: {type: array, items: {type: number}}}
                    at_grid_edge: {type: boolean}
                    creep_speedup: {type: number}
                    runs: {type: array, items: {type: object, properties: {relaxation_time_s: {type: number}, nll: {type: number}, rmse: {type: number}}}}
                    fit_base: {type: object}
                    fit: {type: object}
                    lrt: {type: number}
                    improves: {type: boolean}
                    rescaling_check: {type: [object, "null"]}
                    dem_runs: {type: integer}
                    replicates: {type: integer}
    Calibration:
      type: object
      required: [id, flow, status, progress, request, created_ms, updated_ms]
      properties:
        id: {type: string}
        flow: {type: string, enum: [general, adhesion, radius, contacts]}
        status: {type: string, enum: [running, succeeded, failed]}
        progress:
          type: object
          properties:
            dem_runs: {type: integer}
            planned_runs: {type: integer}
            fraction: {type: number}
        request: {type: object}
        report: {type: [object, "null"], description: "Once succeeded: the CLI's --json object (without wall_s)."}
        error: {type: [string, "null"]}
        runs:
          type: array
          items:
            type: object
            properties:
              key: {type: string}
              label: {type: string}
              job_id: {type: string}
              status: {type: string, enum: [queued, running, succeeded, failed, cancelled]}
              progress: {type: number}
              error: {type: [string, "null"]}
        created_ms: {type: integer}
        updated_ms: {type: integer}
    CalibrationPage:
      allOf:
        - $ref: "#/components/schemas/Page"
        - type: object
          properties:
            items: {type: array, items: {$ref: "#/components/schemas/Calibration"}}
    RecordingPage:
      allOf:
        - $ref: "#/components/schemas/Page"
        - type: object
          properties:
            items: {type: array, items: {$ref: "#/components/schemas/RecordingSummary"}}
    Recording:
      type: object
      description: "One repetition of one lab test (formats/recordings.md): the scenario it was measured under, conditions, series and end values."
      required: [format, id, scenario]
      additionalProperties: false
      properties:
        format: {type: string, enum: [remora.recording/1]}
        id: {type: string, minLength: 1, maxLength: 128, pattern: "^[A-Za-z0-9._:+@-]+$"}
        scenario:
          type: object
          description: "The keys of a simulation scenario of its kind (ScenarioSpec); keys left out take the simulation defaults."
          required: [kind]
          properties:
            kind: {type: string, enum: [bulk_density, drip_droop, rib_drop, pulloff]}
        conditions:
          type: object
          description: "Covariates; unknown keys are kept and reported, not rejected."
          properties:
            temperature_c: {type: number, minimum: -60, maximum: 200}
            relative_humidity: {type: number, minimum: 0, maximum: 1}
            open_time_min: {type: number, minimum: 0}
            batch: {type: [string, number]}
        channels:
          type: object
          description: "Series by name: residual_mass_g and fill_height_mm against t_s (t = 0 at the start of the turn), force_n against displacement_mm; at least 2 points, t_s increasing."
          additionalProperties:
            type: object
            required: [values]
            properties:
              t_s: {type: array, items: {type: number}}
              displacement_mm: {type: array, items: {type: number}}
              values: {type: array, items: {type: number}}
              sigma:
                description: "The instrument's stated standard deviation: one number or one per point (> 0)."
                oneOf:
                  - {type: number, exclusiveMinimum: 0}
                  - {type: array, items: {type: number, exclusiveMinimum: 0}}
        scalars:
          type: object
          description: "End values: a scalar the kind's simulation gives (residual_mass_g, dropped_mass_g, bulk_density_kg_m3, peak_force_n, thickness_cv, ...) or peel_strength_mpa (kept, simulated by none)."
          additionalProperties: {type: number}
        notes: {type: string}
    RecordingCsv:
      type: object
      description: "One CSV series (a header t_s,CHANNEL or displacement_mm,force_n, then two numbers a line) with the JSON beside it: a scenario and an id, or a recording without the CSV's channel."
      required: [csv]
      additionalProperties: false
      properties:
        csv: {type: string}
        id: {type: string}
        scenario: {type: object}
        recording: {type: object}
    RecordingSummary:
      type: object
      properties:
        id: {type: string}
        kind: {type: string}
        channels:
          type: object
          additionalProperties:
            type: object
            properties:
              axis: {type: string, enum: [t_s, displacement_mm]}
              points: {type: integer}
              from: {type: number}
              to: {type: number}
        scalars: {type: object, additionalProperties: {type: number}}
        conditions: {type: object}
        unknown_conditions: {type: array, items: {type: string}, description: condition keys the format does not name (kept)}
        unsimulated: {type: array, items: {type: string}, description: recorded observables no scenario simulates (kept)}
        created_ms: {type: integer}
    Job:
      type: object
      properties:
        id: {type: string}
        kind: {type: string, enum: [simulate]}
        study_id: {type: [string, "null"]}
        status: {$ref: "#/components/schemas/State"}
        attempts: {type: integer, description: "runs of it started, less those interrupted because the process running them stopped (an interruption is not an attempt)"}
        max_attempts: {type: integer}
        interruptions: {type: integer, description: "times the process running it stopped (kill -9, a crash) and it went back to the queue uncounted"}
        lease_worker: {type: [string, "null"]}
        lease_expires_ms: {type: [integer, "null"]}
        cancel_requested: {type: boolean}
        error: {type: [string, "null"]}
        progress: {type: number}
        particles: {type: [integer, "null"]}
        created_ms: {type: integer}
        started_ms: {type: [integer, "null"]}
        finished_ms: {type: [integer, "null"]}
        wall_s: {type: [number, "null"]}
    SimResult:
      type: object
      properties:
        kind: {type: string}
        scalars: {type: object, additionalProperties: {type: number}}
        series: {type: object}
        maps: {type: object, description: "maps over the tape (thickness_mm): {nx, ny, x_mm, y_mm, values[j*nx+i]}"}
        manifest: {type: object}
        performance: {type: object}
        final_state: {$ref: "#/components/schemas/Frame"}
    Frame:
      type: object
      description: "The particles and walls at the end of a run, in mm (rounded to 32-bit floats): every particle up to 60,000, beyond that every `particles_every`-th; walls as triangles (infinite planes as squares around the particles)."
      required: [time_s, particle_count, particles_every, x_mm, y_mm, z_mm, radius_mm, material, materials, walls]
      properties:
        time_s: {type: number}
        particle_count: {type: integer, minimum: 0}
        particles_every: {type: integer, minimum: 1}
        x_mm: {type: array, items: {type: number}}
        y_mm: {type: array, items: {type: number}}
        z_mm: {type: array, items: {type: number}}
        radius_mm: {type: array, items: {type: number}}
        material: {type: array, items: {type: integer, minimum: 0}, description: "index into materials"}
        materials: {type: array, items: {type: string}}
        walls:
          type: array
          items:
            type: object
            required: [shape, material, vertices_mm, triangles]
            properties:
              shape: {type: string, description: "plane, sphere, rectangle, ribbed, tube, mesh, ..."}
              material: {type: string}
              vertices_mm: {type: array, items: {type: array, items: {type: number}, minItems: 3, maxItems: 3}}
              triangles: {type: array, items: {type: array, items: {type: integer, minimum: 0}, minItems: 3, maxItems: 3}}
    Templates:
      type: object
      required: [studies, scenarios]
      properties:
        studies:
          type: array
          items:
            type: object
            required: [file, spec]
            properties:
              file: {type: string}
              name: {type: string}
              spec: {type: object, description: "a Study request body"}
        scenarios:
          type: array
          items:
            type: object
            required: [kind, spec]
            properties:
              kind: {type: string}
              spec: {type: object}
    Analysis:
      type: object
      description: "The JSON of `remora fit --json` (docs/doe.md): anova, coefficients, fit_statistics, canonical, equations, diagnostics, fit_summary, reduction, box_cox, ridge, noise, with `constant: false, estimable: true`. A response that does not vary over the design answers `{response, constant: true, estimable: false, value, runs, reason}` (no ANOVA exists); one the study's model cannot be fitted to (aliased, singular, too few runs, or a scalar the results lack) answers `{response, constant: false, estimable: false, reason}`."
      required: [response, constant, estimable]
      properties:
        response: {type: string}
        constant: {type: boolean, description: "true: the response does not vary over the design (range zero or inside rounding)"}
        estimable: {type: boolean, description: "false: no fit exists; `reason` says why"}
        value: {type: number, description: "the constant value (constant responses only)"}
        runs: {type: integer}
        reason: {type: string, description: "why there is no ANOVA (constant or not estimable only)"}
        partial: {type: boolean, description: "present (true) with ?partial=true"}
        runs_used: {type: integer}
        runs_left_out: {type: array, items: {type: integer}, description: "standard orders of the runs not (yet) succeeded"}
        anova: {type: array, items: {type: object}}
        coefficients: {type: array, items: {type: object}}
        fit_statistics: {type: object}
        noise:
          type: object
          description: "the design's response range against its replicate noise: noise_limited is true when the range is not larger than pure noise spans over as many runs in 95 % of cases (noise_range_95 = the 95 % quantile of the range of runs normal samples x the pure-error SD: a surface fitted to noise); noise_range is the mean such range, d2(runs) x SD; identical_replicates when the replicates repeat one deterministic run"
          properties:
            runs: {type: integer}
            replicated_points: {type: integer}
            pure_error_df: {type: integer}
            pure_error_sd: {type: [number, "null"]}
            response_range: {type: number}
            noise_range: {type: [number, "null"]}
            noise_range_95: {type: [number, "null"]}
            range_over_noise: {type: [number, "null"]}
            noise_limited: {type: boolean}
            identical_replicates: {type: boolean}
            verdict: {type: string}
      additionalProperties: true
    Solution:
      type: object
      properties:
        rank: {type: integer}
        factors: {type: object, additionalProperties: {type: number}}
        coded: {type: object, additionalProperties: {type: number}}
        predicted: {type: object, additionalProperties: {type: number}}
        desirability: {type: number}
        intervals: {type: array, items: {type: object}}
    Comparison:
      type: object
      required: [status]
      properties:
        status: {type: string, description: "not_configured | not_queued | queued | running | succeeded | failed | cancelled"}
        reason: {type: string, description: "why there is no comparison (not_configured, not_queued)"}
        replicates: {type: integer}
        level: {type: number}
        baseline:
          type: object
          properties:
            name: {type: string}
            set: {type: object, additionalProperties: {type: number}}
        optimum_factors: {type: object, additionalProperties: {type: number}, description: "the factor values of the optimum arm (the confirmation run's)"}
        progress: {type: number, minimum: 0, maximum: 1}
        runs:
          type: array
          items:
            type: object
            properties:
              arm: {type: string, enum: [baseline, optimum]}
              replicate: {type: integer, minimum: 0}
              job_id: {type: string}
              status: {$ref: "#/components/schemas/State"}
              progress: {type: number}
              attempts: {type: integer}
              seed: {type: [integer, "null"]}
              error: {type: [string, "null"]}
              results: {type: [object, "null"], additionalProperties: {type: number}}
        responses:
          type: object
          description: "once every replicate succeeded, per response"
          additionalProperties:
            type: object
            properties:
              goal: {type: [string, "null"]}
              baseline: {type: object, description: "n, mean, std_dev, variance, cv_percent, median, min, max"}
              optimum: {type: object}
              comparison: {type: object, description: "as `remora compare --json` (a = baseline, b = optimum): sd_reduction_percent, cv_reduction_percent, variance_ratio, f_test, levene, brown_forsythe, welch_t, mean_change {level, difference, difference_ci, difference_df, ratio, ratio_ci, change_percent, change_percent_ci}"}
              improvement_percent: {type: number, description: "the optimum's improvement in % of the baseline's mean: smaller is better for minimize, larger for maximize"}
              improvement_ci: {type: [array, "null"], items: {type: number}, minItems: 2, maxItems: 2, description: "Fieller's interval of it at `level` (null when the baseline's mean is inside its own noise)"}
              significant: {type: boolean, description: "the interval of the difference of the means excludes 0"}
              reason: {type: string, description: "why a statistic is missing (no spread, no goal, a mean of 0)"}
    Optimum:
      type: object
      properties:
        factors: {type: array, items: {type: string}}
        goals: {type: array, items: {type: object}}
        solutions: {type: array, items: {$ref: "#/components/schemas/Solution"}, description: "empty when no goal can take part (see reason)"}
        skipped_goals:
          type: array
          description: "goals left out of the desirability: on a constant response, a response the model cannot be fitted to, or limits that cannot be resolved"
          items:
            type: object
            properties:
              response: {type: string}
              reason: {type: string}
        indistinct_levels:
          type: array
          description: "factors whose levels the runs cannot tell apart: every pair of runs differing only in the factor's level gave identical results to rounding, so those levels do not reach what the scenario measures and the fit's verdict on the factor is an artefact"
          items:
            type: object
            properties:
              factor: {type: string}
              levels: {type: array, items: {type: array, items: {type: number}}}
              pairs: {type: integer}
              message: {type: string}
        warnings: {type: array, items: {type: string}, description: "one sentence per factor with indistinct levels, per skipped goal and per response whose range is not above its replicate noise, naming it"}
        reason: {type: [string, "null"], description: "why there are no solutions (null when there are)"}
        confirmation:
          type: object
          description: "status: not_queued | queued | running | succeeded | failed | cancelled; when succeeded, observed scalars and checks against the prediction interval."
          properties:
            job_id: {type: string}
            status: {type: string}
            factors: {type: object, additionalProperties: {type: number}}
            observed: {type: object, additionalProperties: {type: number}}
            inside_prediction_interval: {type: boolean}
            error: {type: [string, "null"], description: "the failed confirmation run's error"}
            checks: {type: array, items: {type: object}}
