/*
 * The few functions of CPython's stable ABI that python.h calls, declared here so that the
 * Python FMUs' binaries compile without Python's headers, for any platform: on Linux the
 * symbols are the host process's own (a Python host, or libpython loaded before the FMU);
 * on Windows they are imported from python3.dll (the stable ABI's DLL, any Python 3.x).
 * Only functions, never data or struct fields, so that no layout of a Python version is
 * assumed. Reference counts go through Py_IncRef/Py_DecRef.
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

#ifdef _WIN32
#define PYAPI __declspec(dllimport)
#else
#define PYAPI
#endif

PYAPI int Py_IsInitialized(void);
PYAPI void Py_InitializeEx(int);
PYAPI PyThreadState *PyEval_SaveThread(void);
PYAPI PyGILState_STATE PyGILState_Ensure(void);
PYAPI void PyGILState_Release(PyGILState_STATE);
PYAPI void Py_IncRef(PyObject *);
PYAPI void Py_DecRef(PyObject *);
PYAPI wchar_t *Py_DecodeLocale(const char *, size_t *);
PYAPI PyObject *PyUnicode_DecodeFSDefault(const char *);
PYAPI const char *PyUnicode_AsUTF8AndSize(PyObject *, Py_ssize_t *);
PYAPI PyObject *PyObject_Str(PyObject *);
PYAPI PyObject *PyObject_GetAttrString(PyObject *, const char *);
PYAPI PyObject *PyObject_CallObject(PyObject *, PyObject *);
PYAPI PyObject *PyObject_CallFunction(PyObject *, const char *, ...);
PYAPI PyObject *Py_VaBuildValue(const char *, va_list);
PYAPI PyObject *Py_CompileString(const char *, const char *, int);
PYAPI PyObject *PyEval_EvalCode(PyObject *, PyObject *, PyObject *);
PYAPI PyObject *PyEval_GetBuiltins(void);
PYAPI PyObject *PyImport_AddModule(const char *);
PYAPI PyObject *PyModule_GetDict(PyObject *);
PYAPI int PyDict_SetItemString(PyObject *, const char *, PyObject *);
PYAPI PyObject *PyDict_GetItemString(PyObject *, const char *);
PYAPI char *PyByteArray_AsString(PyObject *);
PYAPI Py_ssize_t PyByteArray_Size(PyObject *);
PYAPI void PyErr_Fetch(PyObject **, PyObject **, PyObject **);
PYAPI void PyErr_Clear(void);

#endif
