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
    ScenarioSpec:
      type: object
      required: [kind]
      description: Any scenario spec of the engine (`remora scenario example KIND` prints one); `kind` selects it.
      properties:
        kind: {type: string, description: "pulloff | drip_droop | rib_drop (bulk_density when the engine has it)"}
      additionalProperties: true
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
        manifest: {type: object}
        performance: {type: object}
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
