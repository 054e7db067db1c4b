/*
 * FMU states for runtime.h (included by it): fmi*GetFMUState, SetFMUState, FreeFMUState and
 * their serialization. Every state is a Saved in the checked registry (runtime.h), so that
 * a pointer that is not one (never one, freed, another FMU's) is refused without being read;
 * serialized bytes are checked (header, size, every value) before they become a state. An
 * exported pythonfmu slave's state (MODEL_SLAVE) also holds the slave's own part (its
 * _fmu_state_to_bytes), serialized after the State with its length.
 */

/* ---- FMU states ----------------------------------------------------------------------- */
static Status get_state(void *comp, const char *function, void **state)
{
    Saved *saved;
    BEGIN(function, ANY_PHASE);
    NOT_NULL(function, state);
    if (*state) { /* a state given back to be reused */
        saved = find_state(*state);
        if (!saved)
            return FAIL("%s: *FMUState is not a state of " MODEL_IDENTIFIER " (NULL for a new one, or one this "
                        "FMU returned and that was not freed)", function);
    } else {
        saved = new_state(c);
        if (!saved)
            return FAIL("%s: out of memory", function);
    }
#ifdef MODEL_SLAVE
    {
        char message[512];
        unsigned char *blob = NULL;
        size_t size = 0;
        if (model_save(c->model, &blob, &size, message, sizeof message) != 1) {
            if (!*state)
                free_states(saved, NULL);
            return FAIL("%s: %s", function, message);
        }
        free(saved->blob);
        saved->blob = blob;
        saved->blob_size = size;
    }
#endif
    saved->s = c->s;
    *state = saved;
    return RT_OK;
}

/* The state's values: finite, a phase, and past initialization the rules of the
   parameters and of the state (0 and a message when not). */
static int check_state(const State *s, char *msg, size_t n)
{
    char buf[32], why[400];
    for (int i = 0; i < N_VARS; i++)
        if (!isfinite(s->v[i])) {
            snprintf(msg, n, "%s = %s in the state: must be a finite number", NAMES[i], repr(s->v[i], buf, sizeof buf));
            return 0;
        }
    for (int i = 0; i < N_VARS; i++)
        if (VAR_TYPE[i] == TYPE_INTEGER && !(s->v[i] == floor(s->v[i]) && fabs(s->v[i]) <= 2147483647.0)) {
            snprintf(msg, n, "%s = %s in the state: must be an Integer (int32)", NAMES[i],
                     repr(s->v[i], buf, sizeof buf));
            return 0;
        }
    for (int i = 0; i < N_INTERNAL; i++)
        if (!isfinite(s->w[i])) {
            snprintf(msg, n, "internal value %d = %s in the state: must be a finite number", i,
                     repr(s->w[i], buf, sizeof buf));
            return 0;
        }
    if (!(isfinite(s->time) && isfinite(s->start_time) && isfinite(s->tolerance) && s->tolerance > 0.0 &&
          isfinite(s->stop_time) && isfinite(s->event_time) && isfinite(s->completed[0]) &&
          isfinite(s->completed[1]) && (s->stop_defined == 0 || s->stop_defined == 1))) {
        snprintf(msg, n, "the times and the tolerance in the state must be finite (tolerance positive)");
        return 0;
    }
    if (s->phase != INSTANTIATED && s->phase != INITIALIZATION && s->phase != STEP_COMPLETE &&
        s->phase != STEP_FAILED && s->phase != TERMINATED && s->phase != EVENT_MODE &&
        s->phase != CONTINUOUS_TIME_MODE) {
        snprintf(msg, n, "phase %d in the state is not a state of the FMU", (int)s->phase);
        return 0;
    }
    if (s->last_step != RT_OK && s->last_step != RT_DISCARD) {
        snprintf(msg, n, "last doStep status %d in the state is not OK or Discard", (int)s->last_step);
        return 0;
    }
    if (s->phase & (RUNNING | TERMINATED)) {
        if (!model_check_parameters(s->v, why, sizeof why) || !model_check_state(s->v, why, sizeof why)) {
            snprintf(msg, n, "%s", why);
            return 0;
        }
    }
    return 1;
}

static Status set_state(void *comp, const char *function, void *state)
{
    char message[512];
    Saved *saved;
    State t;
    BEGIN(function, ANY_PHASE);
    NOT_NULL(function, state);
    saved = find_state(state);
    if (!saved)
        return FAIL("%s: FMUState is not a state of " MODEL_IDENTIFIER " (one that " F_GET_STATE " or "
                    F_DESERIALIZE " returned and that was not freed)", function);
    /* the model's hooks rebuild what they keep from it; on failure nothing changes */
    t = saved->s;
#ifdef MODEL_SLAVE
    if (model_load(c->model, t.v, t.w, saved->blob, saved->blob_size, message, sizeof message) != 1)
        return FAIL("%s: %s", function, message);
#else
    if (model_restored(c->model, t.v, t.w, t.phase, t.tolerance, message, sizeof message) != 1)
        return FAIL("%s: %s", function, message);
#endif
    c->s = t;
    return RT_OK;
}

static Status free_state(void *comp, const char *function, void **state)
{
    BEGIN(function, ANY_PHASE);
    NOT_NULL(function, state);
    if (!*state)
        return RT_OK;
    if (!free_states(*state, NULL))
        return FAIL("%s: *FMUState is not a state of " MODEL_IDENTIFIER " (freed already?)", function);
    *state = NULL;
    return RT_OK;
}

/* Serialized: this header, then State (native byte order: for this platform's binaries); an
   exported slave's then the length of its own part (uint64_t) and that part. */
#define SERIAL_MAGIC "helifmu-state"
#define SERIAL_VERSION 3
typedef struct {
    char magic[16];
    uint32_t version, state_size, n_vars, n_internal;
    char model[64];
    char guid[64];
} Header;

static void make_header(Header *h)
{
    memset(h, 0, sizeof *h);
    strncpy(h->magic, SERIAL_MAGIC, sizeof h->magic - 1);
    h->version = SERIAL_VERSION;
    h->state_size = (uint32_t)sizeof(State);
    h->n_vars = N_VARS;
    h->n_internal = N_INTERNAL;
    strncpy(h->model, MODEL_IDENTIFIER, sizeof h->model - 1);
    strncpy(h->guid, MODEL_GUID, sizeof h->guid - 1);
}

/* The bytes of the slave's part of a serialized state (none for other models). */
static size_t serialized_blob(const Saved *saved)
{
#ifdef MODEL_SLAVE
    return sizeof(uint64_t) + saved->blob_size;
#else
    (void)saved;
    return 0;
#endif
}

static Status serialized_size(void *comp, const char *function, void *state, size_t *size)
{
    BEGIN(function, ANY_PHASE);
    NOT_NULL(function, size);
    Saved *saved = state ? find_state(state) : NULL;
    if (!saved)
        return FAIL("%s: FMUState is not a state of " MODEL_IDENTIFIER, function);
    *size = sizeof(Header) + sizeof(State) + serialized_blob(saved);
    return RT_OK;
}

static Status serialize(void *comp, const char *function, void *state, unsigned char bytes[], size_t size)
{
    Saved *saved;
    Header h;
    BEGIN(function, ANY_PHASE);
    NOT_NULL(function, bytes);
    saved = state ? find_state(state) : NULL;
    if (!saved)
        return FAIL("%s: FMUState is not a state of " MODEL_IDENTIFIER, function);
    if (size < sizeof h + sizeof(State) + serialized_blob(saved))
        return FAIL("%s: size = %s bytes is too small (the serialized size is %s)", function, ZU(size),
                    ZU(sizeof h + sizeof(State) + serialized_blob(saved)));
    make_header(&h);
    memcpy(bytes, &h, sizeof h);
    memcpy(bytes + sizeof h, &saved->s, sizeof(State));
#ifdef MODEL_SLAVE
    {
        uint64_t length = saved->blob_size;
        memcpy(bytes + sizeof h + sizeof(State), &length, sizeof length);
        if (saved->blob_size)
            memcpy(bytes + sizeof h + sizeof(State) + sizeof length, saved->blob, saved->blob_size);
    }
#endif
    return RT_OK;
}

static Status deserialize(void *comp, const char *function, const unsigned char bytes[], size_t size, void **state)
{
    Header mine, theirs;
    State s;
    Saved *saved = NULL;
    char message[512];
#ifdef MODEL_SLAVE
    const unsigned char *blob;
    size_t blob_size;
    unsigned char *copy;
#endif
    BEGIN(function, ANY_PHASE);
    NOT_NULL(function, state);
    if (size && !bytes)
        return FAIL("%s: argument serializedState must not be NULL", function);
    make_header(&mine);
    if (size < sizeof theirs || (memcpy(&theirs, bytes, sizeof theirs), memcmp(theirs.magic, mine.magic, sizeof mine.magic)))
        return FAIL("%s: these %s bytes are not a serialized helifmu FMU state", function, ZU(size));
    theirs.model[sizeof theirs.model - 1] = theirs.guid[sizeof theirs.guid - 1] = '\0';
    if (theirs.version != mine.version || strcmp(theirs.model, mine.model) || strcmp(theirs.guid, mine.guid) ||
        theirs.state_size != mine.state_size || theirs.n_vars != mine.n_vars || theirs.n_internal != mine.n_internal)
        return FAIL("%s: the state is of %s %s (format %u), not of this FMU, " MODEL_IDENTIFIER " " MODEL_GUID
                    " (format %u)", function, theirs.model, theirs.guid, (unsigned)theirs.version,
                    (unsigned)SERIAL_VERSION);
#ifdef MODEL_SLAVE
    {
        const size_t fixed = sizeof theirs + sizeof(State) + sizeof(uint64_t);
        uint64_t length = 0;
        if (size >= fixed)
            memcpy(&length, bytes + fixed - sizeof length, sizeof length);
        if (size < fixed || length != size - fixed)
            return FAIL("%s: %s bytes: a state of this FMU has %s and the length of the slave's part that it "
                        "holds", function, ZU(size), ZU(fixed));
        blob_size = (size_t)length;
    }
#else
    if (size != sizeof theirs + sizeof(State))
        return FAIL("%s: %s bytes: a state of this FMU has %s", function, ZU(size), ZU(sizeof theirs + sizeof(State)));
#endif
    memcpy(&s, bytes + sizeof theirs, sizeof s);
    if (!check_state(&s, message, sizeof message))
        return FAIL("%s: %s", function, message);
#ifdef MODEL_SLAVE
    blob = bytes + sizeof theirs + sizeof s + sizeof(uint64_t);
    if (model_check_blob(c->model, blob, blob_size, message, sizeof message) != 1)
        return FAIL("%s: %s", function, message);
#endif
    if (*state) {
        saved = find_state(*state);
        if (!saved)
            return FAIL("%s: *FMUState is not a state of " MODEL_IDENTIFIER " (NULL for a new one)", function);
    }
#ifdef MODEL_SLAVE
    copy = (unsigned char *)malloc(blob_size ? blob_size : 1);
    if (!copy)
        return FAIL("%s: out of memory", function);
    memcpy(copy, blob, blob_size);
#endif
    if (!*state) {
        saved = new_state(c);
        if (!saved) {
#ifdef MODEL_SLAVE
            free(copy);
#endif
            return FAIL("%s: out of memory", function);
        }
    }
#ifdef MODEL_SLAVE
    free(saved->blob);
    saved->blob = copy;
    saved->blob_size = blob_size;
#endif
    saved->s = s;
    *state = saved;
    return RT_OK;
}
