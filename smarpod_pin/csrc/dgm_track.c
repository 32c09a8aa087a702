/* The warm DGM as one CPython function: track() of dgm.c (concatenated before this file) called
 * on the caller's actuator buffer, and its result built as the DGMResult and Pose objects the
 * Python path builds (smarpod_pin.dgm.result.new_result, new_pose): the same fields, the same
 * floats (the pose's rotation matrix made on first use, Pose._R). A CPython extension module of
 * its own (_smarpod_dgm_track), built and loaded by smarpod_pin.cbuild (smarpod_pin.compiled.DGM_TRACK);
 * called by DGMSolver.track and .warm (smarpod_pin.dgm.solver).
 *
 * track_one(ctx, q, x, y, z, tol, max_iter, check_travel, require_certificate, opts) with
 *   ctx  = (K, DGMResult, Pose, frame): K the kernel constants (a native float64 ndarray, see
 *          smarpod_pin.dgm.kernel_layout), the two classes, the result's ResultFrame;
 *   q    = the actuator values: a C-contiguous native float64 ndarray (3, 2) or (6,) [m];
 *   x, y, z = the passive start [m]; tol [m], max_iter, check_travel, require_certificate;
 *   opts = (options, conv, fixed, k0, k1, k2, convention, pivot, pivot_mode): the PoseOptions, its
 *          kernel codes (smarpod_pin.compiled.pose_codes) and its three fields.
 * returns the DGMResult with its pose set; None when Newton fails (or the root is not certified
 * the nearest to the start, if required); the int status NON_FINITE or OUT_OF_TRAVEL when the
 * kernel refuses q (the caller raises the typed error); NotImplemented when q is not such an
 * array or the pose is not finite (the caller takes its general path).
 */
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

static PyObject *EMPTY;
static PyObject *K_RESIDUAL, *K_ITERATIONS, *K_FEASIBLE, *K_MODE, *K_JOINTS, *K_PLATFORM, *K_OPTIONS,
    *K_FRAME, *K_POSE, *K_X, *K_Y, *K_Z, *K_RX, *K_RY, *K_RZ, *K_CONVENTION, *K_PIVOT,
    *K_PIVOT_MODE;

static PyObject *float_tuple(const double *v, int n)
{
    PyObject *t = PyTuple_New(n);
    if (t == NULL)
        return NULL;
    for (int i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(v[i]);
        if (f == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, f);
    }
    return t;
}

/* object.__new__(cls), then object.__setattr__ of n (key, value) pairs (the values' references
 * stolen): what smarpod_pin.dgm.result.new_result does, without a frozen dataclass's __setattr__. */
static PyObject *new_instance(PyObject *cls, int n, PyObject **keys, PyObject **values)
{
    PyObject *obj = NULL;
    int ok = 1;
    for (int i = 0; i < n; i++)
        ok = ok && values[i] != NULL;
    if (ok)
        obj = PyBaseObject_Type.tp_new((PyTypeObject *)cls, EMPTY, NULL);
    for (int i = 0; i < n && obj != NULL; i++)
        if (PyObject_GenericSetAttr(obj, keys[i], values[i]) < 0)
            Py_CLEAR(obj);
    for (int i = 0; i < n; i++)
        Py_XDECREF(values[i]);
    return obj;
}

/* The 6 values of q if it is a C-contiguous native float64 ndarray (3, 2) or (6,), else 0. */
static int actuators(PyObject *q, double qa[6])
{
    if (!PyArray_Check(q))
        return 0;
    PyArrayObject *a = (PyArrayObject *)q;
    npy_intp *n = PyArray_DIMS(a);
    int shaped = (PyArray_NDIM(a) == 2 && n[0] == 3 && n[1] == 2) || (PyArray_NDIM(a) == 1 && n[0] == 6);
    if (!shaped || PyArray_TYPE(a) != NPY_DOUBLE || !PyArray_IS_C_CONTIGUOUS(a) || !PyArray_ISNOTSWAPPED(a))
        return 0;
    memcpy(qa, PyArray_DATA(a), 6 * sizeof(double));
    return 1;
}

static PyObject *track_one(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 10 || !PyTuple_Check(args[0]) || PyTuple_GET_SIZE(args[0]) != 4 || !PyTuple_Check(args[9])
        || PyTuple_GET_SIZE(args[9]) != 9) {
        PyErr_SetString(PyExc_TypeError, "track_one(ctx, q, x, y, z, tol, max_iter, check_travel, "
                                         "require_certificate, opts): see smarpod_pin/csrc/dgm_track.c");
        return NULL;
    }
    PyObject *ctx = args[0], *opts = args[9];
    double qa[6];
    if (!actuators(args[1], qa))
        Py_RETURN_NOTIMPLEMENTED;
    double x = PyFloat_AsDouble(args[2]), y = PyFloat_AsDouble(args[3]), z = PyFloat_AsDouble(args[4]);
    double tol = PyFloat_AsDouble(args[5]);
    long max_iter = PyLong_AsLong(args[6]);
    int check_travel = PyObject_IsTrue(args[7]), require_certificate = PyObject_IsTrue(args[8]);
    long conv = PyLong_AsLong(PyTuple_GET_ITEM(opts, 1)), fixed = PyLong_AsLong(PyTuple_GET_ITEM(opts, 2));
    double k0 = PyFloat_AsDouble(PyTuple_GET_ITEM(opts, 3)), k1 = PyFloat_AsDouble(PyTuple_GET_ITEM(opts, 4)),
           k2 = PyFloat_AsDouble(PyTuple_GET_ITEM(opts, 5));
    if (PyErr_Occurred())
        return NULL;
    PyObject *K = PyTuple_GET_ITEM(ctx, 0);
    if (!PyArray_Check(K) || PyArray_TYPE((PyArrayObject *)K) != NPY_DOUBLE
        || !PyArray_IS_C_CONTIGUOUS((PyArrayObject *)K) || !PyArray_ISNOTSWAPPED((PyArrayObject *)K)
        || PyArray_SIZE((PyArrayObject *)K) != K_SIZE) {
        PyErr_SetString(PyExc_TypeError, "track_one: ctx[0] must be the kernel constants (K_SIZE native floats)");
        return NULL;
    }
    double out[OUT_SIZE];
    int status = track((const double *)PyArray_DATA((PyArrayObject *)K), qa, x, y, z, tol, max_iter,
                       check_travel, (int)conv, (int)fixed, k0, k1, k2, out);
    if (status == NON_FINITE || status == OUT_OF_TRAVEL)
        return PyLong_FromLong(status);
    if (status != OK || (require_certificate && out[OUT_CERT] == 0.0))
        Py_RETURN_NONE;
    const double *p = out + OUT_POSE;
    for (int i = 0; i < 6; i++)
        if (!isfinite(p[i]))
            Py_RETURN_NOTIMPLEMENTED;
    PyObject *options = PyTuple_GET_ITEM(opts, 0), *convention = PyTuple_GET_ITEM(opts, 6),
             *pivot = PyTuple_GET_ITEM(opts, 7), *pivot_mode = PyTuple_GET_ITEM(opts, 8);
    /* no _R: the pose makes its rotation matrix on first use (the descriptor Pose._R) */
    PyObject *pose_keys[9] = {K_X, K_Y, K_Z, K_RX, K_RY, K_RZ, K_CONVENTION, K_PIVOT, K_PIVOT_MODE};
    Py_INCREF(convention);
    Py_INCREF(pivot);
    Py_INCREF(pivot_mode);
    PyObject *pose_values[9] = {
        PyFloat_FromDouble(p[0]), PyFloat_FromDouble(p[1]), PyFloat_FromDouble(p[2]), PyFloat_FromDouble(p[3]),
        PyFloat_FromDouble(p[4]), PyFloat_FromDouble(p[5]), convention, pivot, pivot_mode,
    };
    PyObject *pose = new_instance(PyTuple_GET_ITEM(ctx, 2), 9, pose_keys, pose_values);
    if (pose == NULL)
        return NULL;
    PyObject *frame = PyTuple_GET_ITEM(ctx, 3);
    Py_INCREF(options);
    Py_INCREF(frame);
    PyObject *keys[9] = {K_RESIDUAL, K_ITERATIONS, K_FEASIBLE, K_MODE, K_JOINTS, K_PLATFORM, K_OPTIONS,
                         K_FRAME, K_POSE};
    PyObject *values[9] = {
        PyFloat_FromDouble(out[OUT_RESIDUAL]), PyLong_FromLong((long)out[OUT_ITER]),
        PyBool_FromLong(out[OUT_FEASIBLE] != 0.0), PyLong_FromLong((long)out[OUT_MODE]),
        float_tuple(out + OUT_JOINTS, 9), float_tuple(out + OUT_PLATFORM, 12), options, frame, pose,
    };
    return new_instance(PyTuple_GET_ITEM(ctx, 1), 9, keys, values);
}

/* warm_one(ctx, tol, max_iter, opts, q, guess): track_one from a previous DGMResult's passive values,
 * travel checked, no certificate; the DGMResult, or None in every other case (guess not a DGMResult,
 * q not a native float64 ndarray (3, 2) or (6,), q refused, Newton failed, a non-finite pose): the
 * caller's general path then runs (its fallback, or its typed error). */
static PyObject *warm_one(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 6 || !PyTuple_Check(args[0]) || PyTuple_GET_SIZE(args[0]) != 4) {
        PyErr_SetString(PyExc_TypeError, "warm_one(ctx, tol, max_iter, opts, q, guess): see "
                                         "smarpod_pin/csrc/dgm_track.c");
        return NULL;
    }
    PyObject *guess = args[5];
    if ((PyObject *)Py_TYPE(guess) != PyTuple_GET_ITEM(args[0], 1))
        Py_RETURN_NONE;
    PyObject *joints = PyObject_GetAttr(guess, K_JOINTS);
    if (joints == NULL)
        return NULL;
    if (!PyTuple_Check(joints) || PyTuple_GET_SIZE(joints) != 9) {
        Py_DECREF(joints);
        Py_RETURN_NONE;
    }
    PyObject *call[10] = {args[0], args[4], PyTuple_GET_ITEM(joints, 2), PyTuple_GET_ITEM(joints, 5),
                          PyTuple_GET_ITEM(joints, 8), args[1], args[2], Py_True, Py_False, args[3]};
    PyObject *res = track_one(self, call, 10);
    Py_DECREF(joints);
    if (res == NULL || Py_TYPE(res) == (PyTypeObject *)PyTuple_GET_ITEM(args[0], 1))
        return res;
    Py_DECREF(res);
    Py_RETURN_NONE;
}

static PyMethodDef METHODS[] = {
    {"track_one", (PyCFunction)(void (*)(void))track_one, METH_FASTCALL,
     "The warm DGM of one set of actuator values as a DGMResult (see smarpod_pin/csrc/dgm_track.c)."},
    {"warm_one", (PyCFunction)(void (*)(void))warm_one, METH_FASTCALL,
     "track_one from a previous DGMResult, or None (see smarpod_pin/csrc/dgm_track.c)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef MODULE = {PyModuleDef_HEAD_INIT, "_smarpod_dgm_track", NULL, -1, METHODS,
                                    NULL, NULL, NULL, NULL};

static int intern(PyObject **key, const char *name)
{
    *key = PyUnicode_InternFromString(name);
    return *key != NULL;
}

PyMODINIT_FUNC PyInit__smarpod_dgm_track(void)
{
    import_array();
    EMPTY = PyTuple_New(0);
    if (EMPTY == NULL || !intern(&K_RESIDUAL, "residual") || !intern(&K_ITERATIONS, "iterations")
        || !intern(&K_FEASIBLE, "feasible") || !intern(&K_MODE, "mode") || !intern(&K_JOINTS, "joints")
        || !intern(&K_PLATFORM, "platform") || !intern(&K_OPTIONS, "options") || !intern(&K_FRAME, "frame")
        || !intern(&K_POSE, "pose") || !intern(&K_X, "x") || !intern(&K_Y, "y") || !intern(&K_Z, "z")
        || !intern(&K_RX, "rx") || !intern(&K_RY, "ry") || !intern(&K_RZ, "rz")
        || !intern(&K_CONVENTION, "convention") || !intern(&K_PIVOT, "pivot")
        || !intern(&K_PIVOT_MODE, "pivot_mode"))
        return NULL;
    return PyModule_Create(&MODULE);
}
