"""The layout of the arrays :func:`microgait.execution._jit_loop.chunk_is_quiet` reads
(filled by :class:`microgait.execution.quiet_chunks.QuietChunks`); no numba needed here."""

#: ``flags`` of ``chunk_is_quiet`` (int64), in this order
(
    F_WATCH,  # 1: prove chunks quiet inside the loop; 0: run to s1 without looking
    F_CHUNK,  # steps per monitoring chunk
    F_STOP_EVERY,  # stop at chunks whose trial step count is a multiple of it (0: never)
    F_BASE_STEPS,  # the trial's step count at the stride's step 0
    F_GRASP_CLEAR,  # 1: no gripper carries a partial no-touch run into the chunk
    F_COLLISIONS,  # 1: the collision watch is on
    F_WINDOW,  # the wrench monitor's averaging window [steps]
    F_COM_VEL,  # sensordata address of the COM velocity
    F_ANGMOM,  # sensordata address of the angular momentum
    F_CONTACT_SIZE,  # bytes per mjContact
    F_CONTACT_DIST,  # byte offset of mjContact.dist
    F_CONTACT_GEOM,  # byte offset of mjContact.geom
    F_ARENA_BYTES,  # size of the arena [bytes]
    F_RAIL,  # owner code of a rail geom
    F_OTHER,  # owner code of a geom of no robot part
    F_HISTORY,  # rows of momentum history from earlier strides
    N_FLAGS,
) = range(17)

#: ``params`` of ``chunk_is_quiet`` (float64): robot mass [kg], time step [s], the
#: trial's start x [m], traversal [m], simulated-time budget [s] (inf: none)
P_MASS, P_DT, P_X_START, P_TRAVERSAL, P_SIM_BUDGET, N_PARAMS = range(6)

#: ``bound`` of ``chunk_is_quiet`` (float64): the wrench monitor's state after its
#: last query (:meth:`~microgait.execution.monitor.WrenchMonitor.bound_state`): valid,
#: reference point (3), last wrench (6), last margin, 1 / characteristic length, the
#: trial's minimum margin, the threshold
B_VALID, B_REF, B_W0, B_MARGIN, B_INV_L, B_MIN, B_THRESHOLD, N_BOUND = 0, 1, 4, 10, 11, 12, 13, 14
