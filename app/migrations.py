"""The store's schema, as the steps that build it: migration ``k`` takes a database from version ``k`` to ``k + 1``.

A database records its version in ``PRAGMA user_version``; the store runs
the steps it lacks when it opens it, so an old file is brought forward in
place and never rebuilt.
"""

from __future__ import annotations

MIGRATIONS: list[str] = [
    # 1: boards, jobs, progress snapshots
    """
    CREATE TABLE boards (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        created REAL NOT NULL,
        name TEXT,
        width INTEGER NOT NULL,
        height INTEGER NOT NULL,
        tiles INTEGER NOT NULL,
        target_size INTEGER NOT NULL,
        has_seed INTEGER NOT NULL,
        source TEXT NOT NULL,
        generator TEXT,
        instance TEXT NOT NULL
    );
    CREATE TABLE jobs (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        board_id INTEGER NOT NULL REFERENCES boards(id) ON DELETE CASCADE,
        planner TEXT NOT NULL,
        timeout_s REAL NOT NULL,
        max_nodes INTEGER,
        options TEXT NOT NULL,
        start TEXT,
        status TEXT NOT NULL,
        reason TEXT,
        attempts INTEGER NOT NULL DEFAULT 0,
        cancel_requested INTEGER NOT NULL DEFAULT 0,
        created REAL NOT NULL,
        started REAL,
        finished REAL,
        worker TEXT,
        progress TEXT,
        result TEXT
    );
    CREATE INDEX jobs_status ON jobs(status, id);
    CREATE INDEX jobs_board ON jobs(board_id, id);
    CREATE TABLE progress (
        job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
        at REAL NOT NULL,
        nodes INTEGER,
        frontier INTEGER,
        best_h REAL,
        elapsed REAL,
        phase TEXT
    );
    CREATE INDEX progress_job ON progress(job_id, at);
    """,
    # 2: who submitted a job: the token's name (null without tokens) and the key fair use counts by
    """
    ALTER TABLE jobs ADD COLUMN token_name TEXT;
    ALTER TABLE jobs ADD COLUMN owner TEXT;
    CREATE INDEX jobs_owner ON jobs(owner, status);
    """,
    # 3: boards made in the viewer's editor name the board they were edited from
    """
    ALTER TABLE boards ADD COLUMN origin INTEGER;
    """,
    # 4: the length of the best plan so far in a progress snapshot (runs that improve a plan)
    """
    ALTER TABLE progress ADD COLUMN length INTEGER;
    """,
    # 5: plans of a board (uploaded, tilted in the viewer, or a solved job's), and the best bound
    # proved for its start; solved jobs already stored give their plans and bounds
    """
    CREATE TABLE plans (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        board_id INTEGER NOT NULL REFERENCES boards(id) ON DELETE CASCADE,
        created REAL NOT NULL,
        name TEXT,
        moves TEXT NOT NULL,
        length INTEGER NOT NULL,
        source TEXT NOT NULL,
        planner TEXT,
        job_id INTEGER REFERENCES jobs(id) ON DELETE SET NULL,
        token_name TEXT
    );
    CREATE UNIQUE INDEX plans_moves ON plans(board_id, moves);
    CREATE INDEX plans_best ON plans(board_id, length, id);
    ALTER TABLE boards ADD COLUMN lower_bound INTEGER;
    INSERT OR IGNORE INTO plans (board_id, created, moves, length, source, planner, job_id, token_name)
        SELECT board_id, COALESCE(finished, created), json_extract(result, '$.moves'),
               length(json_extract(result, '$.moves')), 'job', planner, id, token_name
        FROM jobs
        WHERE status = 'solved' AND start IS NULL AND json_extract(result, '$.verified')
        ORDER BY id;
    UPDATE boards SET lower_bound = (
        SELECT MAX(json_extract(result, '$.lower_bound')) FROM jobs
        WHERE jobs.board_id = boards.id AND jobs.start IS NULL AND jobs.result IS NOT NULL);
    """,
]
