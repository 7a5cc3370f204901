"""Pieces every subject uses.

Modules::

    validation  -- require_finite / require_range / require_positive: ValueError naming the
                   parameter, its value and the valid range
    poses       -- the 12-vector pose layout of all pose ports
    vec3        -- a fast 3-vector cross product for per-stage code
    models      -- the urdf/ package: make_parser, add_model (no network)
    simulation  -- make_simulator: integrator, accuracy and context accuracy in one place
    solvers     -- solve_with_fallback: SNOPT first, IPOPT as fallback
    progress    -- Progress: a bar on a terminal, plain lines in a log
    long_runs   -- RunJournal / run_batches: finished batches journaled as they finish, --resume;
                   process_pool: workers that die with their parent
"""
