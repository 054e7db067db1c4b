/*
 * The hooks that only an exported pythonfmu slave has (model.h defines MODEL_SLAVE; see
 * runtime.h), over python.h: its object is helifmu.export.adapter.SlaveAdapter, which drives
 * the slave (its setters, getters, setup_experiment, ..., its FMU-state hooks). Each hook
 * is a call of one of the adapter's methods; after every call the slave's log_queue goes to
 * the host's logger (drain_log), each message with its own status.
 */

static void model_set_logger(void *model, void (*log)(void *, int, const char *), void *instance)
{
    PyModel *m = (PyModel *)model;
    m->log = log;
    m->instance = instance;
}

/* adapter.next_log() is "" when the queue is empty, else "<status digit><message>" */
static void drain_log(void *model)
{
    PyModel *m = (PyModel *)model;
    for (int k = 0; k < 10000; k++) {
        PyObject *fn = PyObject_GetAttrString(m->obj, "next_log"), *text = NULL;
        const char *s = NULL;
        Py_ssize_t len = 0;
        if (fn)
            text = PyObject_CallObject(fn, NULL);
        if (text)
            s = PyUnicode_AsUTF8AndSize(text, &len);
        if (s && len > 0 && m->log)
            m->log(m->instance, s[0] - '0', s + 1);
        if (!s)
            PyErr_Clear();
        if (fn) Py_DecRef(fn);
        if (text) Py_DecRef(text);
        if (!s || len == 0)
            return;
    }
}

/* adapter.method(args of fmt) as a new reference, or NULL with the exception in msg */
static PyObject *call_object(PyModel *m, const char *method, char *msg, size_t n, const char *fmt, ...)
{
    PyObject *result;
    va_list ap;
    va_start(ap, fmt);
    result = call_method(m, method, msg, n, fmt, ap);
    va_end(ap);
    drain_log(m);
    return result;
}

static int model_values_set(void *m, double *v, double *w, char *msg, size_t n)
{
    return call(m, v, w, "set_and_get", msg, n, "()");
}

static int model_experiment(void *m, double *v, double *w, int tol_defined, double tol, double start,
                            int stop_defined, double stop, char *msg, size_t n)
{
    return call(m, v, w, "setup_experiment", msg, n, "(iddid)", tol_defined, tol, start, stop_defined, stop);
}

static int model_event(void *m, double *v, double *w, const char *method, char *msg, size_t n)
{
    return call(m, v, w, method, msg, n, "()");
}

static int model_reset(void *m, char *msg, size_t n)
{
    double v[N_VARS], w[N_INTERNAL] = {0};
    memcpy(v, START, sizeof v);
    return call(m, v, w, "reset", msg, n, "()");
}

#if N_STRINGS
/* Each string staged, then all set through the slave's setters at once (or none). */
static int model_set_strings(void *m, double *v, double *w, const unsigned vr[], size_t count, const char *const value[],
                             char *msg, size_t n)
{
    char ignored[8];
    for (size_t i = 0; i < count; i++)
        if (call(m, v, w, "stage_string", msg, n, "(Is)", vr[i], value[i]) != 1) {
            call(m, v, w, "commit_strings", ignored, sizeof ignored, "(i)", 0);
            return -1;
        }
    return call(m, v, w, "commit_strings", msg, n, "(i)", 1);
}

/* The UTF-8 of each string, NUL-terminated bytearrays the instance keeps until the next get. */
static int model_get_strings(void *model, const unsigned vr[], size_t count, const char *value[], char *msg, size_t n)
{
    PyModel *m = (PyModel *)model;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject **got = (PyObject **)calloc(count, sizeof(PyObject *));
    int ok = got != NULL;
    if (!got)
        snprintf(msg, n, "out of memory");
    for (size_t i = 0; ok && i < count; i++) {
        got[i] = call_object(m, "get_string", msg, n, "(I)", vr[i]);
        ok = got[i] != NULL && PyByteArray_Size(got[i]) > 0;
        if (got[i] && !ok)
            snprintf(msg, n, "the adapter gave no text for value reference %u", vr[i]);
    }
    if (ok) {
        for (size_t i = 0; i < m->n_strings; i++)
            if (m->strings[i]) Py_DecRef(m->strings[i]);
        free(m->strings);
        m->strings = got;
        m->n_strings = count;
        for (size_t i = 0; i < count; i++)
            value[i] = PyByteArray_AsString(got[i]);
    } else if (got) {
        for (size_t i = 0; i < count; i++)
            if (got[i]) Py_DecRef(got[i]);
        free(got);
    }
    PyGILState_Release(gil);
    return ok ? 1 : -1;
}

#endif

/* The slave's state as bytes (_fmu_state_to_bytes of _get_fmu_state), in a malloc'd copy. */
static int model_save(void *model, unsigned char **blob, size_t *size, char *msg, size_t n)
{
    PyModel *m = (PyModel *)model;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *bytes = call_object(m, "save_state", msg, n, "()");
    int ok = 0;
    if (bytes) {
        Py_ssize_t len = PyByteArray_Size(bytes);
        *blob = (unsigned char *)malloc(len > 0 ? (size_t)len : 1);
        if (*blob) {
            memcpy(*blob, PyByteArray_AsString(bytes), (size_t)len);
            *size = (size_t)len;
            ok = 1;
        } else {
            snprintf(msg, n, "out of memory");
        }
        Py_DecRef(bytes);
    }
    PyGILState_Release(gil);
    return ok;
}

/* adapter.method(bytearray of blob): load_state or check_state */
static int with_blob(void *model, double *v, double *w, const char *method, const unsigned char *blob, size_t size,
                     char *msg, size_t n)
{
    PyModel *m = (PyModel *)model;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *bytes = PyByteArray_FromStringAndSize((const char *)blob, (Py_ssize_t)size);
    int done = -1;
    if (!bytes)
        describe_exception("cannot pass the state to Python", msg, n);
    PyGILState_Release(gil);
    if (bytes)
        done = call(model, v, w, method, msg, n, "(O)", bytes);
    gil = PyGILState_Ensure();
    if (bytes) Py_DecRef(bytes);
    PyGILState_Release(gil);
    (void)m;
    return done;
}

static int model_load(void *m, double *v, double *w, const unsigned char *blob, size_t size, char *msg, size_t n)
{
    return with_blob(m, v, w, "load_state", blob, size, msg, n);
}

static int model_check_blob(void *m, const unsigned char *blob, size_t size, char *msg, size_t n)
{
    double v[N_VARS], w[N_INTERNAL] = {0};
    memcpy(v, START, sizeof v);
    return with_blob(m, v, w, "check_state", blob, size, msg, n);
}
