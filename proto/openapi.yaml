openapi: 3.1.0
info:
  title: SSVEP Reach service
  version: 1.0.0
  description: |
    REST API of `reach serve`. Every body is JSON (snake_case), except the
    recording upload (application/octet-stream), `/trials.csv` (text/csv) and `/metrics`
    (Prometheus text). Times are ISO-8601 UTC strings ending in `Z`; ids are integers > 0.

    Conventions (the server enforces all of them; proto/README.md has the details):
    - Auth: `Authorization: Bearer <token>` on every route but `GET /api/v1/health`.
      No or an unparsable header → 401 `auth.missing_token`; unknown or revoked token → 401
      `auth.invalid_token`; a role not in the operation's `x-roles` → 403 `auth.forbidden`.
      Auth is checked before the body is parsed and before ids are looked up (no 404 without a
      token); only a body over the size limit is refused (413) before auth.
    - Request bodies: `Content-Type: application/json` (else 415 `http.unsupported_media_type`),
      at most 1 MiB (else 413 `http.body_too_large`; recording uploads have their own limit).
      Unknown fields are rejected (400 `request.unknown_field`); `field` in the error names the
      offending field as a dotted path (`source.kind`, `targets.2.0`).
    - Query parameters: unknown ones → 400 `request.unknown_field`; bad values → 400
      `request.invalid_field` with `field` = the parameter name.
    - Lists: `{"items": [...], "next": <id>|null}` in ascending id; `?after=<id>` (default 0)
      returns items with id > after, `?limit=` 1..500 (default 50).
    - Every 4xx/5xx body is `schemas/error.json`; codes are in proto/errors.md.
    - Unknown route → 404 `http.not_found`; a known route with another method → 405
      `http.method_not_allowed` (with an `Allow` header). Too many failed authentications from one
      address in a minute → 429 `auth.rate_limited` with `Retry-After` (a valid token still passes).
    - WebSockets (`/ws/...`, outside `/api/v1`) are described here as their HTTP upgrade; the
      messages are proto/ws/*.schema.json.

    `x-roles` on each operation lists the roles allowed: admin (everything, tokens), operator
    (subjects, recordings, calibrations, models, sessions), supervisor (read everything, write nothing).
servers:
  - url: /api/v1
security:
  - bearer: []
tags:
  - name: service
    description: Liveness, events and alerts, Prometheus metrics.
  - name: tokens
    description: Bearer tokens and their roles; the caller's own (any role), creating, listing and revoking them (admin).
  - name: subjects
    description: The people who use the BCI; everything else belongs to one.
  - name: recordings
    description: Uploaded EEG recordings (GDF, EDF, BDF, .mat) and their GDF export.
  - name: calibrations
    description: Calibration runs that train a subject's decoder and velocity model.
  - name: models
    description: Trained calibration models, versioned per subject, one of them active.
  - name: sessions
    description: Online reaching sessions and their state transitions.
  - name: results
    description: Trials, their steps (JSON or CSV) and the per-method summary of their metrics.
  - name: experiments
    description: The paper's study run on a virtual cohort in the background.
  - name: websocket
    description: WebSocket upgrades (outside /api/v1); the messages are in proto/ws.

paths:
  /health:
    get:
      operationId: getHealth
      tags: [service]
      summary: Liveness; no token needed.
      security: []
      x-public: true
      responses:
        '200':
          description: The server is up.
          content:
            application/json:
              schema: {$ref: 'schemas/health.json'}
        '429': {$ref: '#/components/responses/RateLimited'}

  /me:
    get:
      operationId: getMe
      tags: [tokens]
      summary: The caller's token (role, label, id).
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      responses:
        '200':
          description: The caller's token.
          content:
            application/json:
              schema: {$ref: 'schemas/me.json'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /tokens:
    post:
      operationId: createToken
      tags: [tokens]
      summary: Create a token; the secret is in this response only.
      security: [{bearer: []}]
      x-roles: [admin]
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'schemas/token-create-request.json'}
      responses:
        '201':
          description: Created.
          headers:
            Location: {$ref: '#/components/headers/Location'}
          content:
            application/json:
              schema: {$ref: 'schemas/token-created.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}
    get:
      operationId: listTokens
      tags: [tokens]
      summary: Every token (active and revoked), never the secrets.
      security: [{bearer: []}]
      x-roles: [admin]
      parameters:
        - {$ref: '#/components/parameters/After'}
        - {$ref: '#/components/parameters/Limit'}
      responses:
        '200':
          description: A page of tokens.
          content:
            application/json:
              schema: {$ref: 'schemas/token-list.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /tokens/{token_id}:
    parameters:
      - {$ref: '#/components/parameters/TokenId'}
    delete:
      operationId: revokeToken
      tags: [tokens]
      summary: Revoke a token (it stops working at once for new requests and upgrades; open WebSockets stay open until they close).
      security: [{bearer: []}]
      x-roles: [admin]
      responses:
        '204': {description: Revoked.}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /subjects:
    post:
      operationId: createSubject
      tags: [subjects]
      summary: Create a subject with a unique code and optional notes.
      security: [{bearer: []}]
      x-roles: [admin, operator]
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'schemas/subject-create-request.json'}
      responses:
        '201':
          description: Created.
          headers:
            Location: {$ref: '#/components/headers/Location'}
          content:
            application/json:
              schema: {$ref: 'schemas/subject.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409':
          description: '`subject.conflict`: the code is taken.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}
    get:
      operationId: listSubjects
      tags: [subjects]
      summary: A page of the subjects, in ascending id.
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      parameters:
        - {$ref: '#/components/parameters/After'}
        - {$ref: '#/components/parameters/Limit'}
      responses:
        '200':
          description: A page of subjects.
          content:
            application/json:
              schema: {$ref: 'schemas/subject-list.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /subjects/{subject_id}:
    parameters:
      - {$ref: '#/components/parameters/SubjectId'}
    get:
      operationId: getSubject
      tags: [subjects]
      summary: One subject (code, notes, times).
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      responses:
        '200':
          description: The subject.
          content:
            application/json:
              schema: {$ref: 'schemas/subject.json'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}
    patch:
      operationId: updateSubject
      tags: [subjects]
      summary: Change the code and/or the notes (at least one).
      security: [{bearer: []}]
      x-roles: [admin, operator]
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'schemas/subject-patch-request.json'}
      responses:
        '200':
          description: The subject after the change (updated_utc set).
          content:
            application/json:
              schema: {$ref: 'schemas/subject.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: '`subject.conflict`: the new code is taken.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}
    delete:
      operationId: deleteSubject
      tags: [subjects]
      summary: Delete the subject and all it owns (recordings and their files, calibrations, models, sessions, trials, steps).
      security: [{bearer: []}]
      x-roles: [admin, operator]
      responses:
        '204': {description: Deleted.}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: '`subject.has_live_session`: a session of the subject is created, running or paused, or a calibration of it is running.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /devices:
    get:
      operationId: listDevices
      tags: [recordings]
      summary: The amplifier plugins of libeegdev present, and which sessions and calibrations may open.
      description: |
        A source {"kind": "device"} may open only the plugins the server's allowed_devices lists
        (--allowed-devices, REACH_ALLOWED_DEVICES): a device string can name files (the datafile
        plugin replays GDF, BDF and EDF in real time).
      security: [{bearer: []}]
      x-roles: [admin, operator]
      responses:
        '200':
          description: The plugins.
          content:
            application/json:
              schema: {$ref: 'schemas/devices.json'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /subjects/{subject_id}/recordings:
    parameters:
      - {$ref: '#/components/parameters/SubjectId'}
    post:
      operationId: uploadRecording
      tags: [recordings]
      summary: Upload a GDF, EDF, BDF or MATLAB .mat recording (streamed to disk, size-limited).
      description: |
        The body is the raw file. The server streams it to `var/recordings/`, computes its
        SHA-256, then opens it with the reader of `format` to fill srate_hz, n_channels,
        n_samples and meta (file_name = `name`, channel_names, ...). A file the reader rejects
        is deleted and answered 422 with the reader's `data.*` code. Bigger than the upload
        limit (`--max-upload-mib`, default 512 MiB) → 413 `http.body_too_large`.
      security: [{bearer: []}]
      x-roles: [admin, operator]
      parameters:
        - name: format
          in: query
          required: true
          schema: {enum: [gdf, edf, bdf, mat]}
        - name: name
          in: query
          required: false
          description: The original file name (kept in meta.file_name); 1..255 characters, no '/'.
          schema: {type: string, minLength: 1, maxLength: 255, pattern: '^[^/]+$'}
      requestBody:
        required: true
        content:
          application/octet-stream:
            schema: {type: string, contentMediaType: application/octet-stream}
      responses:
        '201':
          description: Stored.
          headers:
            Location: {$ref: '#/components/headers/Location'}
          content:
            application/json:
              schema: {$ref: 'schemas/recording.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415':
          description: '`http.unsupported_media_type`: Content-Type is not application/octet-stream.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '422':
          description: 'The file does not parse as `format` (`data.parse`, `data.truncated`, `data.bad_type`, `data.non_finite`, `data.missing_variable`, ...).'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}
    get:
      operationId: listRecordings
      tags: [recordings]
      summary: A page of the subject's recordings (metadata only), in ascending id.
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      parameters:
        - {$ref: '#/components/parameters/After'}
        - {$ref: '#/components/parameters/Limit'}
      responses:
        '200':
          description: A page of the subject's recordings.
          content:
            application/json:
              schema: {$ref: 'schemas/recording-list.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /recordings/{recording_id}:
    parameters:
      - {$ref: '#/components/parameters/RecordingId'}
    get:
      operationId: getRecording
      tags: [recordings]
      summary: The recording's metadata (not its samples).
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      responses:
        '200':
          description: The recording.
          content:
            application/json:
              schema: {$ref: 'schemas/recording.json'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}
    delete:
      operationId: deleteRecording
      tags: [recordings]
      summary: Delete a recording and its files (retention is the operator's).
      description: |
        The calibrations and sessions that recorded it keep a null recording_id. A recording a
        live session or a running calibration writes or reads is refused: 409 `recording.in_use`.
      security: [{bearer: []}]
      x-roles: [admin]
      responses:
        '204':
          description: Deleted.
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: '`recording.in_use`: a live session or a running calibration uses it. `recording.elsewhere`: another server keeps its files (`error.owner` names it); delete it there.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /recordings/{recording_id}/data:
    parameters:
      - {$ref: '#/components/parameters/RecordingId'}
    get:
      operationId: exportRecording
      tags: [recordings]
      summary: The recording's samples and markers as GDF 2, EDF+ or BDF+ (MNE, EEGLAB and libbiosig read them).
      description: |
        GDF 2.20 with float32 samples in µV (exact for the server's own recordings) and every
        event with its code, sample and duration; EDF+ (16-bit) or BDF+ (24-bit) with each
        channel's physical range from its data and every event as an annotation whose text is
        its label (proto/markers.md: cue, flicker onset, rest, session, trial, decision, alert,
        gaze). Channel labels and the sampling rate as recorded; the patient field holds the
        subject code only. An upload asked for in its own format is returned as it came; a
        .mat recording (epochs) cannot be exported: 422.
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      parameters:
        - name: format
          in: query
          required: false
          schema: {enum: [gdf, edf, bdf], default: gdf}
      responses:
        '200':
          description: The file (Content-Disposition names it).
          content:
            application/octet-stream:
              schema: {type: string, contentMediaType: application/octet-stream}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: '`recording.elsewhere`: another server''s var directory keeps the files; `error.owner` names it and its public URL.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /subjects/{subject_id}/calibrations:
    parameters:
      - {$ref: '#/components/parameters/SubjectId'}
    post:
      operationId: startCalibration
      tags: [calibrations]
      summary: Start a calibration run; it trains a model that becomes the subject's active one.
      description: |
        Runs the calibration protocol (blocks of cued flicker trials) on the source, records the
        EEG (origin calibration, format reach-f32), trains the model and stores it activated.
        Follow it on the `ws` URL or by polling GET /calibrations/{id}.
        404 `subject.not_found`, `recording.not_found` (field source.recording_id);
        422 `request.impossible` when the recording belongs to another subject or is too short
        for the protocol.
      security: [{bearer: []}]
      x-roles: [admin, operator]
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'schemas/calibration-create-request.json'}
      responses:
        '202':
          description: Accepted; runs in the background.
          headers:
            Location: {$ref: '#/components/headers/Location'}
          content:
            application/json:
              schema: {$ref: 'schemas/calibration-accepted.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: '`calibration.conflict`: the subject is being calibrated already; `stream.busy`: no EEG bridge, or another session or calibration uses it; `recording.elsewhere` (field source.recording_id): another server keeps the recording''s files.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '507':
          description: '`recordings.full`, `recordings.unwritable`: its EEG could not be kept, so it does not start.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}
    get:
      operationId: listCalibrations
      tags: [calibrations]
      summary: A page of the subject's calibration runs, in ascending id.
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      parameters:
        - {$ref: '#/components/parameters/After'}
        - {$ref: '#/components/parameters/Limit'}
      responses:
        '200':
          description: A page of the subject's calibrations.
          content:
            application/json:
              schema: {$ref: 'schemas/calibration-list.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /calibrations/{calibration_id}:
    parameters:
      - {$ref: '#/components/parameters/CalibrationId'}
    get:
      operationId: getCalibration
      tags: [calibrations]
      summary: One calibration run (status, progress; when done its report and model id).
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      responses:
        '200':
          description: Status, progress, and when done the report and the model id.
          content:
            application/json:
              schema: {$ref: 'schemas/calibration.json'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /subjects/{subject_id}/models:
    parameters:
      - {$ref: '#/components/parameters/SubjectId'}
    get:
      operationId: listModels
      tags: [models]
      summary: The subject's models by version (summaries, without the model JSON).
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      parameters:
        - {$ref: '#/components/parameters/After'}
        - {$ref: '#/components/parameters/Limit'}
      responses:
        '200':
          description: A page of models.
          content:
            application/json:
              schema: {$ref: 'schemas/model-list.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

    post:
      operationId: importModel
      tags: [models]
      summary: Import a model trained elsewhere (the file `reach calibrate --model-out` writes).
      description: |
        The body is the model file as written (schemas/calibration-model.json, format_version 1).
        It is parsed as a session will load it and its decoder is built; a model this server
        cannot use is answered 422 `data.model_format` naming the field. It gets the subject's
        next version, no calibration, and becomes the active model unless `activate=false`.
        Whether its channels and rate fit a session's source is checked when the session is
        created (422 `calib.model_mismatch`).
      security: [{bearer: []}]
      x-roles: [admin, operator]
      parameters:
        - name: activate
          in: query
          required: false
          schema: {enum: ['true', 'false'], default: 'true'}
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'schemas/calibration-model.json'}
      responses:
        '201':
          description: Imported.
          headers:
            Location: {$ref: '#/components/headers/Location'}
          content:
            application/json:
              schema: {$ref: 'schemas/model-summary.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /models/{model_id}:
    parameters:
      - {$ref: '#/components/parameters/ModelId'}
    get:
      operationId: getModel
      tags: [models]
      summary: One model with its full model JSON.
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      responses:
        '200':
          description: The model with its JSON.
          content:
            application/json:
              schema: {$ref: 'schemas/model.json'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /subjects/{subject_id}/models/{model_id}/activate:
    parameters:
      - {$ref: '#/components/parameters/SubjectId'}
      - {$ref: '#/components/parameters/ModelId'}
    post:
      operationId: activateModel
      tags: [models]
      summary: Make the model the subject's active one (the others become inactive). No body.
      description: 404 `model.not_found` also when the model belongs to another subject.
      security: [{bearer: []}]
      x-roles: [admin, operator]
      responses:
        '200':
          description: The model summary, now active.
          content:
            application/json:
              schema: {$ref: 'schemas/model-summary.json'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /sessions:
    post:
      operationId: createSession
      tags: [sessions]
      summary: Create an online reaching session (autostart true also starts it).
      description: |
        Defaults: model_id = the subject's active model (none → 422 `model.none`), n_trials 8
        (single) or 3 (multi), or the number of `targets` when given (a different n_trials →
        400 `request.invalid_field`, field n_trials), targets drawn from seed, robot sim, pace
        realtime, seed drawn by the server, autostart false, source.subject_seed (virtual, gaze)
        = the subject_seed of the virtual calibration that trained the model, else the
        subject's id. The response's `config` is the request with every default filled.
        Targets closer than the target radius (25 px) to an edge → 400 `request.invalid_field`
        (field `targets.<i>` or `targets.<i>.<j>`).
        404 `subject.not_found`, `model.not_found` (field model_id), `recording.not_found`
        (field source.recording_id). 422 `calib.model_mismatch` (the model was trained at another
        rate or on other channels than the source), `request.impossible` (a model of another
        subject, robot ur while no robot is configured, a recording of another subject).
      security: [{bearer: []}]
      x-roles: [admin, operator]
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'schemas/session-create-request.json'}
      responses:
        '201':
          description: Created (state created, or running with autostart).
          headers:
            Location: {$ref: '#/components/headers/Location'}
          content:
            application/json:
              schema: {$ref: 'schemas/session.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: '`session.conflict`: robot ur is held by another live session. `recording.elsewhere` (field source.recording_id): another server keeps the replayed recording''s files; `error.owner` names it.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '507':
          description: '`recordings.full`, `recordings.unwritable`: its EEG could not be kept, so it does not start.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}
    get:
      operationId: listSessions
      tags: [sessions]
      summary: A page of the sessions, optionally filtered by subject and state, in ascending id.
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      parameters:
        - {$ref: '#/components/parameters/SubjectIdQuery'}
        - name: state
          in: query
          schema: {$ref: 'schemas/common.json#/$defs/session_state'}
        - {$ref: '#/components/parameters/After'}
        - {$ref: '#/components/parameters/Limit'}
      responses:
        '200':
          description: A page of sessions.
          content:
            application/json:
              schema: {$ref: 'schemas/session-list.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /sessions/{session_id}:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    get:
      operationId: getSession
      tags: [sessions]
      summary: One session (state, config, current trial and counts).
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      responses:
        '200':
          description: State, config, current trial and counts.
          content:
            application/json:
              schema: {$ref: 'schemas/session.json'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /sessions/{session_id}/start:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    post:
      operationId: startSession
      tags: [sessions]
      summary: created → running. No body. Any other state → 409 session.conflict.
      security: [{bearer: []}]
      x-roles: [admin, operator]
      responses:
        '200': {$ref: '#/components/responses/SessionOk'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/SessionConflict'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /sessions/{session_id}/pause:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    post:
      operationId: pauseSession
      tags: [sessions]
      summary: running → paused (arm stopped, session time frozen). No body.
      security: [{bearer: []}]
      x-roles: [admin, operator]
      responses:
        '200': {$ref: '#/components/responses/SessionOk'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/SessionConflict'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /sessions/{session_id}/resume:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    post:
      operationId: resumeSession
      tags: [sessions]
      summary: paused → running. No body.
      security: [{bearer: []}]
      x-roles: [admin, operator]
      responses:
        '200': {$ref: '#/components/responses/SessionOk'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/SessionConflict'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /sessions/{session_id}/stop:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    post:
      operationId: stopSession
      tags: [sessions]
      summary: created|running|paused → stopped (the running trial ends aborted). No body.
      security: [{bearer: []}]
      x-roles: [admin, operator]
      responses:
        '200': {$ref: '#/components/responses/SessionOk'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/SessionConflict'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /trials:
    get:
      operationId: listTrials
      tags: [results]
      summary: Trials without their steps, filtered, in ascending id.
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      parameters: &trial_filters
        - {$ref: '#/components/parameters/SubjectIdQuery'}
        - {$ref: '#/components/parameters/SessionIdQuery'}
        - name: method
          in: query
          schema: {$ref: 'schemas/common.json#/$defs/method'}
        - name: task
          in: query
          schema: {$ref: 'schemas/common.json#/$defs/task'}
        - name: status
          in: query
          schema: {$ref: 'schemas/common.json#/$defs/trial_status'}
        - {$ref: '#/components/parameters/After'}
        - {$ref: '#/components/parameters/Limit'}
      responses:
        '200':
          description: A page of trials.
          content:
            application/json:
              schema: {$ref: 'schemas/trial-list.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /trials.csv:
    get:
      operationId: exportTrialsCsv
      tags: [results]
      summary: The filtered trials' steps as CSV, one row per step.
      description: |
        Same filters and paging as GET /trials (the page is of trials; every step of each).
        The `next` cursor is in the `X-Next-After` response header (absent on the last page).
        Header row, exactly (units in the names):
        `trial_id,session_id,subject_id,method,task,index,attempt,status,k,t_s,class,rho_0,rho_1,rho_2,rho_3,alpha,d,speed_px_s,vx_px_s,vy_px_s,cursor_x_px,cursor_y_px,target_x_px,target_y_px,tcp_x_mm,tcp_y_mm,tcp_z_mm,projected_x_mm,projected_y_mm,tracking_error_mm,gaze,gaze_changes`
        RFC 4180 (comma, CRLF line ends, strings quoted only when needed), numbers with up to
        17 significant digits. A trial without steps gives no rows.
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      parameters: *trial_filters
      responses:
        '200':
          description: CSV.
          headers:
            X-Next-After:
              description: The cursor of the next page (as ?after=); absent on the last page.
              schema: {type: integer, minimum: 1}
          content:
            text/csv:
              schema: {type: string}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /trials/{trial_id}:
    parameters:
      - {$ref: '#/components/parameters/TrialId'}
    get:
      operationId: getTrial
      tags: [results]
      summary: One trial with its metrics and all its steps (by k).
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      responses:
        '200':
          description: The trial with its steps (by k).
          content:
            application/json:
              schema: {$ref: 'schemas/trial-detail.json'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /results/summary:
    get:
      operationId: getResultsSummary
      tags: [results]
      summary: Per method and task, the means of the paper's metrics over ended trials (all subjects without subject_id).
      description: Trials with status hit or failed count; running and aborted ones do not. An unknown subject_id → 404 subject.not_found.
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      parameters:
        - {$ref: '#/components/parameters/SubjectIdQuery'}
      responses:
        '200':
          description: The summary.
          content:
            application/json:
              schema: {$ref: 'schemas/results-summary.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /experiments:
    post:
      operationId: startExperiment
      tags: [experiments]
      summary: Run the paper's study on a virtual cohort in the background.
      description: |
        For each virtual subject 1..N: the calibration, then the single- and multi-target tasks
        with each method (counter-balanced order), on simulated clocks, one subject at a time at
        background priority. Each subject's subject, sessions (config.experiment_id), trials and
        steps are stored as they finish, so GET /trials and /results/summary show them; the
        analysis summary (the `reach experiment --json` object) is kept on the experiment.
        One experiment at a time: 409 `experiment.conflict`.
      security: [{bearer: []}]
      x-roles: [admin, operator]
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'schemas/experiment-create-request.json'}
      responses:
        '202':
          description: Accepted; runs in the background.
          headers:
            Location: {$ref: '#/components/headers/Location'}
          content:
            application/json:
              schema: {$ref: 'schemas/experiment-accepted.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409':
          description: '`experiment.conflict`: an experiment is running already.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}
    get:
      operationId: listExperiments
      tags: [experiments]
      summary: A page of the experiments (virtual-cohort studies), in ascending id.
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      parameters:
        - {$ref: '#/components/parameters/After'}
        - {$ref: '#/components/parameters/Limit'}
      responses:
        '200':
          description: A page of experiments.
          content:
            application/json:
              schema: {$ref: 'schemas/experiment-list.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /experiments/{experiment_id}:
    parameters:
      - {$ref: '#/components/parameters/ExperimentId'}
    get:
      operationId: getExperiment
      tags: [experiments]
      summary: One experiment (status, progress; when done the study's summary).
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      responses:
        '200':
          description: Status, progress, and when done the summary.
          content:
            application/json:
              schema: {$ref: 'schemas/experiment.json'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /events:
    get:
      operationId: listEvents
      tags: [service]
      summary: Events and alerts (server ones have session_id null).
      security: [{bearer: []}]
      x-roles: [admin, operator, supervisor]
      parameters:
        - {$ref: '#/components/parameters/SessionIdQuery'}
        - {$ref: '#/components/parameters/After'}
        - {$ref: '#/components/parameters/Limit'}
      responses:
        '200':
          description: A page of events.
          content:
            application/json:
              schema: {$ref: 'schemas/event-list.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /metrics:
    servers:
      - url: /
    get:
      operationId: getMetrics
      tags: [service]
      summary: Prometheus metrics (outside /api/v1).
      description: |
        Text exposition format 0.0.4. Needs an admin or supervisor token, unless the server runs
        with `--metrics-public true` (then no token is needed and none is checked).
        At least: reach_sessions{state}, reach_decode_latency_seconds (histogram),
        reach_ws_clients, reach_ws_dropped_frames_total, reach_db_write_latency_seconds (histogram),
        reach_http_requests_total{route,status}.
      security: [{bearer: []}]
      x-roles: [admin, supervisor]
      responses:
        '200':
          description: Metrics.
          content:
            text/plain:
              schema: {type: string}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /ws/sessions/{session_id}:
    servers:
      - url: /
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    get:
      operationId: watchSession
      tags: [websocket]
      summary: WebSocket of a live session (proto/ws; proto/README.md §WebSocket).
      description: |
        Upgrade with subprotocols `["reach.v1", "bearer.<token>"]` (the server answers
        `Sec-WebSocket-Protocol: reach.v1`, never the token) or `?token=<token>` with
        `["reach.v1"]`. Every message is a JSON text frame with a `type`:
        server → client ws/server-message.schema.json, client → server
        ws/client-message.schema.json. Auth and Origin are checked at the upgrade (401, 403
        JSON errors, no upgrade). Any role may watch; only admin and operator may send
        control and gaze. A finished session can still be opened (hello, then session with its
        final state).
      security: [{bearer: []}, {query_token: []}]
      x-roles: [admin, operator, supervisor]
      parameters:
        - {$ref: '#/components/parameters/TokenQuery'}
      responses:
        '101': {description: Switching protocols; the first message is hello.}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: '`session.elsewhere`: the session runs on another server sharing the database; `error.owner` names it and its public URL.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /ws/calibrations/{calibration_id}:
    servers:
      - url: /
    parameters:
      - {$ref: '#/components/parameters/CalibrationId'}
    get:
      operationId: watchCalibration
      tags: [websocket]
      summary: WebSocket of a calibration run (hello, calibration, alert, error, pong).
      description: Same upgrade and auth as /ws/sessions/{session_id}; clients may send only ping.
      security: [{bearer: []}, {query_token: []}]
      x-roles: [admin, operator, supervisor]
      parameters:
        - {$ref: '#/components/parameters/TokenQuery'}
      responses:
        '101': {description: Switching protocols; the first message is hello.}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: '`calibration.elsewhere`: the calibration runs on another server sharing the database; `error.owner` names it and its public URL.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /ws/experiments/{experiment_id}:
    servers:
      - url: /
    parameters:
      - {$ref: '#/components/parameters/ExperimentId'}
    get:
      operationId: watchExperiment
      tags: [websocket]
      summary: WebSocket of an experiment (hello, experiment progress, pong).
      description: Same upgrade and auth as /ws/sessions/{session_id}; clients may send only ping.
      security: [{bearer: []}, {query_token: []}]
      x-roles: [admin, operator, supervisor]
      parameters:
        - {$ref: '#/components/parameters/TokenQuery'}
      responses:
        '101': {description: Switching protocols; the first message is hello.}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: '`experiment.elsewhere`: the experiment runs on another server sharing the database; `error.owner` names it and its public URL.'
          content:
            application/json:
              schema: {$ref: 'schemas/error.json'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /ws/eeg:
    servers:
      - url: /
    get:
      operationId: streamEeg
      tags: [websocket]
      summary: The live EEG input (proto/eeg-stream.md) that sessions and calibrations with source kind stream use.
      description: |
        Same upgrade and auth as the other WebSockets. The bridge sends the `eeg.hello` text
        message (answered `{"type": "eeg.ready", "srate_hz", "n_channels"}`), then binary frames;
        a bad message is answered `{"type": "error", "code": "stream.*", ...}` with the connection
        kept. One bridge at a time: a second one gets an `error` with `stream.busy` and is closed
        (1008). A bridge that reconnects must repeat the same hello.
      security: [{bearer: []}, {query_token: []}]
      x-roles: [admin, operator]
      parameters:
        - {$ref: '#/components/parameters/TokenQuery'}
      responses:
        '101': {description: 'Switching protocols; the bridge sends eeg.hello, then frames.'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '429': {$ref: '#/components/responses/RateLimited'}
        '503': {$ref: '#/components/responses/Unavailable'}

components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: 'Authorization: Bearer <token> (tokens from POST /tokens; the first admin token is printed at first start and in var/admin.token).'
    query_token:
      type: apiKey
      in: query
      name: token
      description: WebSocket upgrades only (browsers cannot set headers); or the subprotocol bearer.<token>.

  headers:
    Location:
      description: The new resource's path, e.g. /api/v1/subjects/3.
      schema: {type: string}

  parameters:
    After:
      name: after
      in: query
      description: Return items with id greater than this (the previous page's next).
      schema: {type: integer, minimum: 0, default: 0}
    Limit:
      name: limit
      in: query
      description: Page size.
      schema: {type: integer, minimum: 1, maximum: 500, default: 50}
    TokenId:
      name: token_id
      in: path
      required: true
      schema: {$ref: 'schemas/common.json#/$defs/id'}
    SubjectId:
      name: subject_id
      in: path
      required: true
      schema: {$ref: 'schemas/common.json#/$defs/id'}
    RecordingId:
      name: recording_id
      in: path
      required: true
      schema: {$ref: 'schemas/common.json#/$defs/id'}
    CalibrationId:
      name: calibration_id
      in: path
      required: true
      schema: {$ref: 'schemas/common.json#/$defs/id'}
    ExperimentId:
      name: experiment_id
      in: path
      required: true
      schema: {$ref: 'schemas/common.json#/$defs/id'}
    ModelId:
      name: model_id
      in: path
      required: true
      schema: {$ref: 'schemas/common.json#/$defs/id'}
    SessionId:
      name: session_id
      in: path
      required: true
      schema: {$ref: 'schemas/common.json#/$defs/id'}
    TrialId:
      name: trial_id
      in: path
      required: true
      schema: {$ref: 'schemas/common.json#/$defs/id'}
    SubjectIdQuery:
      name: subject_id
      in: query
      schema: {$ref: 'schemas/common.json#/$defs/id'}
    SessionIdQuery:
      name: session_id
      in: query
      schema: {$ref: 'schemas/common.json#/$defs/id'}
    TokenQuery:
      name: token
      in: query
      description: The bearer token, for WebSocket upgrades only (alternative to the bearer.<token> subprotocol).
      schema: {type: string}

  responses:
    BadRequest:
      description: '`request.malformed_json`, `request.invalid_field`, `request.unknown_field`, `request.missing_field` (field named); a path id that is not a positive integer → `request.invalid_field`.'
      content:
        application/json:
          schema: {$ref: 'schemas/error.json'}
    Unauthorized:
      description: '`auth.missing_token` or `auth.invalid_token`; with `WWW-Authenticate: Bearer`.'
      content:
        application/json:
          schema: {$ref: 'schemas/error.json'}
    Forbidden:
      description: '`auth.forbidden`: the token''s role may not do this (WebSockets: also a disallowed Origin).'
      content:
        application/json:
          schema: {$ref: 'schemas/error.json'}
    NotFound:
      description: '`<resource>.not_found` (subject, token, recording, calibration, model, session, trial), field = the id''s name.'
      content:
        application/json:
          schema: {$ref: 'schemas/error.json'}
    SessionConflict:
      description: '`session.conflict`: the transition is not allowed from the session''s state (the message names both). `session.elsewhere`: the session is live on another server sharing the database; `error.owner` names it and its public URL.'
      content:
        application/json:
          schema: {$ref: 'schemas/error.json'}
    Unavailable:
      description: '`server.unavailable`: the database cannot be reached or written now (a PostgreSQL server restarting, a disk full, a lock held past the busy timeout); with `Retry-After` (s).'
      headers:
        Retry-After:
          schema: {type: integer, minimum: 1}
      content:
        application/json:
          schema: {$ref: 'schemas/error.json'}
    TooLarge:
      description: '`http.body_too_large`.'
      content:
        application/json:
          schema: {$ref: 'schemas/error.json'}
    UnsupportedMediaType:
      description: '`http.unsupported_media_type`: the body is not application/json.'
      content:
        application/json:
          schema: {$ref: 'schemas/error.json'}
    Unprocessable:
      description: '`request.impossible`, `model.none`, `calib.model_mismatch` (valid JSON, impossible request).'
      content:
        application/json:
          schema: {$ref: 'schemas/error.json'}
    RateLimited:
      description: '`auth.rate_limited`; with `Retry-After` (s).'
      content:
        application/json:
          schema: {$ref: 'schemas/error.json'}
    SessionOk:
      description: The session after the transition.
      content:
        application/json:
          schema: {$ref: 'schemas/session.json'}

  schemas:
    Error: {$ref: 'schemas/error.json'}
    Health: {$ref: 'schemas/health.json'}
    Me: {$ref: 'schemas/me.json'}
    TokenCreateRequest: {$ref: 'schemas/token-create-request.json'}
    TokenCreated: {$ref: 'schemas/token-created.json'}
    Token: {$ref: 'schemas/token.json'}
    TokenList: {$ref: 'schemas/token-list.json'}
    SubjectCreateRequest: {$ref: 'schemas/subject-create-request.json'}
    SubjectPatchRequest: {$ref: 'schemas/subject-patch-request.json'}
    Subject: {$ref: 'schemas/subject.json'}
    SubjectList: {$ref: 'schemas/subject-list.json'}
    Recording: {$ref: 'schemas/recording.json'}
    RecordingList: {$ref: 'schemas/recording-list.json'}
    CalibrationCreateRequest: {$ref: 'schemas/calibration-create-request.json'}
    CalibrationAccepted: {$ref: 'schemas/calibration-accepted.json'}
    Calibration: {$ref: 'schemas/calibration.json'}
    CalibrationList: {$ref: 'schemas/calibration-list.json'}
    ModelSummary: {$ref: 'schemas/model-summary.json'}
    Model: {$ref: 'schemas/model.json'}
    ModelList: {$ref: 'schemas/model-list.json'}
    SessionCreateRequest: {$ref: 'schemas/session-create-request.json'}
    Session: {$ref: 'schemas/session.json'}
    SessionList: {$ref: 'schemas/session-list.json'}
    Trial: {$ref: 'schemas/trial.json'}
    TrialDetail: {$ref: 'schemas/trial-detail.json'}
    TrialList: {$ref: 'schemas/trial-list.json'}
    TrialMetrics: {$ref: 'schemas/metrics.json'}
    Step: {$ref: 'schemas/step.json'}
    ResultsSummary: {$ref: 'schemas/results-summary.json'}
    Event: {$ref: 'schemas/event.json'}
    EventList: {$ref: 'schemas/event-list.json'}
