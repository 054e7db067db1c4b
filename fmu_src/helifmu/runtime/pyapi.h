/*
 * The few functions of CPython's stable ABI that python.h calls, as pointers that
 * python_bind() fills at run time, so that the Python FMUs' binaries compile without
 * Python's headers for every platform and link no Python: the symbols are the host
 * process's when it has them (a Python host, or libpython loaded before the FMU), else
 * those of a libpython (Linux) or python3.dll (Windows, the stable ABI's DLL of any Python
 * 3.x) that python.h loads itself. Only functions, never data or struct fields, so that no
 * layout of a Python version is assumed. Reference counts go through Py_IncRef/Py_DecRef.
 */
#ifndef HELIFMU_PYAPI_H
#define HELIFMU_PYAPI_H
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <wchar.h>

typedef struct _object PyObject;
typedef intptr_t Py_ssize_t;
typedef enum { PyGILState_LOCKED, PyGILState_UNLOCKED } PyGILState_STATE;
typedef struct _ts PyThreadState;
#define Py_file_input 257

/* F(return type, name, parameters) for each function: one list for the pointers, their
   names and their lookup. */
#define PYAPI_FUNCTIONS(F) \
    F(int, Py_IsInitialized, (void)) \
    F(void, Py_InitializeEx, (int)) \
    F(PyThreadState *, PyEval_SaveThread, (void)) \
    F(PyGILState_STATE, PyGILState_Ensure, (void)) \
    F(void, PyGILState_Release, (PyGILState_STATE)) \
    F(void, Py_IncRef, (PyObject *)) \
    F(void, Py_DecRef, (PyObject *)) \
    F(wchar_t *, Py_DecodeLocale, (const char *, size_t *)) \
    F(PyObject *, PyUnicode_DecodeFSDefault, (const char *)) \
    F(const char *, PyUnicode_AsUTF8AndSize, (PyObject *, Py_ssize_t *)) \
    F(PyObject *, PyObject_Str, (PyObject *)) \
    F(PyObject *, PyObject_GetAttrString, (PyObject *, const char *)) \
    F(PyObject *, PyObject_CallObject, (PyObject *, PyObject *)) \
    F(PyObject *, PyObject_CallFunction, (PyObject *, const char *, ...)) \
    F(PyObject *, Py_VaBuildValue, (const char *, va_list)) \
    F(PyObject *, Py_CompileString, (const char *, const char *, int)) \
    F(PyObject *, PyEval_EvalCode, (PyObject *, PyObject *, PyObject *)) \
    F(PyObject *, PyEval_GetBuiltins, (void)) \
    F(PyObject *, PyImport_AddModule, (const char *)) \
    F(PyObject *, PyModule_GetDict, (PyObject *)) \
    F(int, PyDict_SetItemString, (PyObject *, const char *, PyObject *)) \
    F(PyObject *, PyDict_GetItemString, (PyObject *, const char *)) \
    F(char *, PyByteArray_AsString, (PyObject *)) \
    F(Py_ssize_t, PyByteArray_Size, (PyObject *)) \
    F(PyObject *, PyByteArray_FromStringAndSize, (const char *, Py_ssize_t)) \
    F(void, PyErr_Fetch, (PyObject **, PyObject **, PyObject **)) \
    F(void, PyErr_Clear, (void))

/* The pointers carry the functions' own names, so that the code calls Py_IncRef(o) as
   with Python's headers; they are static: nothing of this binary clashes with Python's. */
#define PYAPI_POINTER(ret, name, params) static ret(*name) params;
PYAPI_FUNCTIONS(PYAPI_POINTER)
#undef PYAPI_POINTER

#endif
