/* vpush_lib.sim.pdloop: the 500 Hz explicit torque PD and its sensing, in compiled code.
 *
 * One policy step of ValkyrieSim.run_pd without the Python interpreter between physics steps:
 *
 *     tau_j = clip(K_p,j (ref_j - q_j) - K_d,j qdot_j, -tau_max,j, +tau_max,j)     (N m, 11 joints)
 *
 * from the joint states after the step before, then one stepSimulation; at a sensing step the
 * readings of ValkyrieSim.grab (the same tuples as pybullet's getJointStates, getBasePosition-
 * AndOrientation, getBaseVelocity, getLinkStates(computeLinkVelocity=1, computeForwardKinematics=1)
 * and getContactPoints(robot, plane)), and the ankle damping switched on the feet's normal forces.
 *
 * The module is two things in one shared object:
 *  - a pybullet plugin (initPlugin_vpush, exitPlugin_vpush, executePluginCommand_vpush): loaded
 *    with pybullet.loadPlugin into one physics server, it keeps that server's in-process client;
 *  - a CPython extension, whose run() drives that client through pybullet's own C API. The C API
 *    functions are looked up (dlsym) in the pybullet extension that Python has already loaded, so
 *    the plugin and pybullet share one server and one physics world.
 *
 * The structures below state the ABI of pybullet 3.2.7's C API (SharedMemoryPublic.h, the C API
 * whose SHARED_MEMORY_MAGIC_NUMBER is 202010061); bind() refuses any other API version, and the
 * Python side then keeps its interpreted loop. The server requests are the same, in the same
 * order, as those of the interpreted loop, so the trajectories are the same to the bit.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <dlfcn.h>
#include <math.h>
#include <string.h>
#include <time.h>

#define API_VERSION 202010061
#define STATUS_ACTUAL_STATE 21 /* CMD_ACTUAL_STATE_UPDATE_COMPLETED */
#define STATUS_STEPPED 26      /* CMD_STEP_FORWARD_SIMULATION_COMPLETED */
#define STATUS_CONTACTS 39     /* CMD_CONTACT_POINT_INFORMATION_COMPLETED */
#define STATUS_SYNCED 66       /* CMD_SYNC_BODY_INFO_COMPLETED */
#define STATUS_COLLISION 85    /* CMD_REQUEST_COLLISION_INFO_COMPLETED */
#define CONTROL_TORQUE 1       /* CONTROL_MODE_TORQUE */
#define CONTROL_VELOCITY 0     /* CONTROL_MODE_VELOCITY */
#define NJ 11                  /* actuated joints */
#define MAX_LINKS 64
#define MAX_SLOTS 256

typedef void *Client, *Command, *Status;

struct JointSensorState {
    double q, qd, reaction[6], motor;
};
struct LinkState {
    double pos[3], orn[4], inertial_pos[3], inertial_orn[4], frame_pos[3], frame_orn[4], v[3], w[3];
    double aabb_min[3], aabb_max[3];
};
struct ContactPoint {
    int flags, body_a, body_b, link_a, link_b;
    double pos_a[3], pos_b[3], normal_b[3], distance, normal_force, friction1, friction2, dir1[3], dir2[3];
};
struct ContactInformation {
    int n;
    struct ContactPoint *points;
};
struct PluginContext { /* b3PluginContext: only its first two members are used */
    Client client;
    void *user;
};

static struct {
    Status (*submit)(Client, Command);
    int (*status_type)(Status);
    Command (*state_init)(Client, int);
    int (*state_link_velocity)(Command, int);
    int (*state_forward_kinematics)(Command, int);
    int (*actual_state)(Status, int *, int *, int *, const double **, const double **, const double **,
                        const double **);
    int (*joint_state)(Client, Status, int, struct JointSensorState *);
    int (*link_state)(Client, Status, int, struct LinkState *);
    Command (*control_init)(Client, int, int);
    int (*set_force)(Command, int, double);
    int (*set_velocity)(Command, int, double);
    int (*set_kd)(Command, int, double);
    int (*set_max_force)(Command, int, double);
    Command (*step_init)(Client);
    Command (*contacts_init)(Client);
    void (*contacts_body_a)(Command, int);
    void (*contacts_body_b)(Command, int);
    void (*contacts)(Client, struct ContactInformation *);
    Command (*sync_init)(Client);
    Command (*collision_init)(Client, int);
    int (*aabb)(Status, int, double *, double *);
    void (*multiply_transforms)(const double *, const double *, const double *, const double *, double *, double *);
} b3;

static int bound = 0;
static double step_seconds = 0.0; /* wall time inside stepSimulation, summed over run() calls */
static Client slots[MAX_SLOTS];
static int last_slot = -1;

/* ------------------------------------------------------------------ the plugin */
__attribute__((visibility("default"))) int initPlugin_vpush(struct PluginContext *ctx) {
    for (int i = 0; i < MAX_SLOTS; i++) {
        if (slots[i] == NULL) {
            slots[i] = ctx->client;
            ctx->user = (void *)(Py_ssize_t)(i + 1);
            last_slot = i;
            return API_VERSION;
        }
    }
    last_slot = -1;
    return -1; /* no free slot: pybullet unloads the plugin */
}

__attribute__((visibility("default"))) void exitPlugin_vpush(struct PluginContext *ctx) {
    Py_ssize_t i = (Py_ssize_t)ctx->user - 1;
    if (i >= 0 && i < MAX_SLOTS)
        slots[i] = NULL;
    ctx->user = NULL;
}

__attribute__((visibility("default"))) int executePluginCommand_vpush(struct PluginContext *ctx, const void *args) {
    (void)ctx;
    (void)args;
    return 0;
}

/* ------------------------------------------------------------------ binding to pybullet */
#define LOOKUP(field, name)                                                                     \
    do {                                                                                        \
        *(void **)(&b3.field) = dlsym(lib, name);                                               \
        if (b3.field == NULL) {                                                                 \
            PyErr_Format(PyExc_ImportError, "pybullet at %s does not export %s", path, name); \
            return NULL;                                                                        \
        }                                                                                       \
    } while (0)

static PyObject *bind(PyObject *self, PyObject *args) {
    const char *path;
    int version;
    if (!PyArg_ParseTuple(args, "si", &path, &version))
        return NULL;
    if (version != API_VERSION) {
        PyErr_Format(PyExc_ImportError, "pybullet's C API version is %d; this module states the ABI of %d",
                     version, API_VERSION);
        return NULL;
    }
    void *lib = dlopen(path, RTLD_NOW | RTLD_NOLOAD);
    if (lib == NULL) {
        PyErr_Format(PyExc_ImportError, "pybullet is not loaded from %s", path);
        return NULL;
    }
    LOOKUP(submit, "b3SubmitClientCommandAndWaitStatus");
    LOOKUP(status_type, "b3GetStatusType");
    LOOKUP(state_init, "b3RequestActualStateCommandInit");
    LOOKUP(state_link_velocity, "b3RequestActualStateCommandComputeLinkVelocity");
    LOOKUP(state_forward_kinematics, "b3RequestActualStateCommandComputeForwardKinematics");
    LOOKUP(actual_state, "b3GetStatusActualState");
    LOOKUP(joint_state, "b3GetJointState");
    LOOKUP(link_state, "b3GetLinkState");
    LOOKUP(control_init, "b3JointControlCommandInit2");
    LOOKUP(set_force, "b3JointControlSetDesiredForceTorque");
    LOOKUP(set_velocity, "b3JointControlSetDesiredVelocity");
    LOOKUP(set_kd, "b3JointControlSetKd");
    LOOKUP(set_max_force, "b3JointControlSetMaximumForce");
    LOOKUP(step_init, "b3InitStepSimulationCommand");
    LOOKUP(contacts_init, "b3InitRequestContactPointInformation");
    LOOKUP(contacts_body_a, "b3SetContactFilterBodyA");
    LOOKUP(contacts_body_b, "b3SetContactFilterBodyB");
    LOOKUP(contacts, "b3GetContactPointInformation");
    LOOKUP(sync_init, "b3InitSyncBodyInfoCommand");
    LOOKUP(multiply_transforms, "b3MultiplyTransforms");
    LOOKUP(collision_init, "b3RequestCollisionInfoCommandInit");
    LOOKUP(aabb, "b3GetStatusAABB");
    bound = 1;
    Py_RETURN_NONE;
}

static Client slot_client(int slot) {
    if (!bound) {
        PyErr_SetString(PyExc_RuntimeError, "pdloop.bind() has not run");
        return NULL;
    }
    if (slot < 0 || slot >= MAX_SLOTS || slots[slot] == NULL) {
        PyErr_Format(PyExc_ValueError, "slot %d holds no physics client", slot);
        return NULL;
    }
    return slots[slot];
}

/* The slot the last initPlugin_vpush took, then sync that client's body information. */
static PyObject *claim(PyObject *self, PyObject *noargs) {
    int slot = last_slot;
    last_slot = -1;
    Client c = slot_client(slot);
    if (c == NULL)
        return NULL;
    if (b3.status_type(b3.submit(c, b3.sync_init(c))) != STATUS_SYNCED) {
        PyErr_SetString(PyExc_RuntimeError, "the plugin's client did not sync its bodies");
        return NULL;
    }
    return PyLong_FromLong(slot);
}

/* ------------------------------------------------------------------ tuples like pybullet's */
static PyObject *doubles(const double *x, int n) {
    PyObject *t = PyTuple_New(n);
    if (t == NULL)
        return NULL;
    for (int i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(x[i]);
        if (f == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, f);
    }
    return t;
}

static PyObject *pair(PyObject *a, PyObject *b) { /* steals both; NULL-safe */
    if (a == NULL || b == NULL) {
        Py_XDECREF(a);
        Py_XDECREF(b);
        return NULL;
    }
    PyObject *t = PyTuple_New(2);
    if (t == NULL) {
        Py_DECREF(a);
        Py_DECREF(b);
        return NULL;
    }
    PyTuple_SET_ITEM(t, 0, a);
    PyTuple_SET_ITEM(t, 1, b);
    return t;
}

/* A tuple whose items are given (stolen), NULL if any is NULL. */
static PyObject *tuple_of(int n, PyObject **items) {
    int ok = 1;
    for (int i = 0; i < n; i++)
        ok &= items[i] != NULL;
    PyObject *t = ok ? PyTuple_New(n) : NULL;
    for (int i = 0; i < n; i++) {
        if (t != NULL)
            PyTuple_SET_ITEM(t, i, items[i]);
        else
            Py_XDECREF(items[i]);
    }
    return t;
}

/* ------------------------------------------------------------------ one policy step */
typedef struct {
    Client c;
    int body, plane, left, n_links;
    int joints[NJ], u_index[NJ];
    int links[MAX_LINKS];
    double q[NJ], qd[NJ];
    /* the raw observation row (ValkyriePushEnv._row): mass fractions (base, then links), the pelvis
     * URDF frame in the base inertial frame, the sole offset in the foot frame, 1 / (m g) */
    int right, torso;
    double mass_fraction[MAX_LINKS + 1], to_urdf_pos[3], to_urdf_orn[4], sole[3], inv_weight;
} World;

/* pybullet.getEulerFromQuaternion, to the bit: (roll, pitch, yaw) of the quaternion (x, y, z, w). */
static void euler(const double *quat, double *rpy) {
    const double pi = 3.1415926535897932384626433832795029;
    double sqx = quat[0] * quat[0], sqy = quat[1] * quat[1], sqz = quat[2] * quat[2], squ = quat[3] * quat[3];
    double sarg = -2 * (quat[0] * quat[2] - quat[3] * quat[1]);
    if (sarg <= -0.99999) {
        rpy[0] = 0;
        rpy[1] = -0.5 * pi;
        rpy[2] = 2 * atan2(quat[0], -quat[1]);
    } else if (sarg >= 0.99999) {
        rpy[0] = 0;
        rpy[1] = 0.5 * pi;
        rpy[2] = 2 * atan2(-quat[0], quat[1]);
    } else {
        rpy[0] = atan2(2 * (quat[1] * quat[2] + quat[3] * quat[0]), squ - sqx - sqy + sqz);
        rpy[1] = asin(sarg);
        rpy[2] = atan2(2 * (quat[0] * quat[1] + quat[3] * quat[2]), squ + sqx - sqy - sqz);
    }
}

#define EXTRA 22 /* per sensing step of run_lab: CoM, its velocity, both soles, torso and pelvis quaternions, forces */

/* The 47 raw observation values of ValkyrieSim.readings + ValkyriePushEnv._row, with the same
 * operations in the same order (so the same doubles): joints q, qdot; pelvis velocity and angular
 * velocity, roll, pitch, CoM velocity and position, normal forces / (m g), torso and soles, all
 * relative to the pelvis and rotated by its yaw. */
static void observation_row(const World *w, const double *Q, const double *U, const struct LinkState *ls, double fl,
                            double fr, double *row, double *extra) {
    const double *mf = w->mass_fraction;
    double cx = mf[0] * Q[0], cy = mf[0] * Q[1], cz = mf[0] * Q[2];
    double cvx = mf[0] * U[0], cvy = mf[0] * U[1], cvz = mf[0] * U[2];
    for (int i = 0; i < w->n_links; i++) {
        double mi = mf[i + 1];
        cx += mi * ls[i].pos[0];
        cy += mi * ls[i].pos[1];
        cz += mi * ls[i].pos[2];
        cvx += mi * ls[i].v[0];
        cvy += mi * ls[i].v[1];
        cvz += mi * ls[i].v[2];
    }
    static const double identity[4] = {0.0, 0.0, 0.0, 1.0};
    double ppos[3], porn[4], rpy[3], sole_l[3], sole_r[3], unused[4];
    b3.multiply_transforms(Q, Q + 3, w->to_urdf_pos, w->to_urdf_orn, ppos, porn);
    euler(porn, rpy);
    const struct LinkState *fl_s = &ls[w->left], *fr_s = &ls[w->right], *torso = &ls[w->torso];
    b3.multiply_transforms(fl_s->frame_pos, fl_s->frame_orn, w->sole, identity, sole_l, unused);
    b3.multiply_transforms(fr_s->frame_pos, fr_s->frame_orn, w->sole, identity, sole_r, unused);
    double c_ = cos(rpy[2]), s_ = sin(rpy[2]);
    double px = ppos[0], py = ppos[1], pz = ppos[2];
    double bvx = U[0], bvy = U[1], bvz = U[2], wx = U[3], wy = U[4], wz = U[5];
    double rx = cx - px, ry = cy - py;
    double tx = torso->frame_pos[0] - px, ty = torso->frame_pos[1] - py, tz = torso->frame_pos[2];
    double lx = sole_l[0] - px, ly = sole_l[1] - py, lz = sole_l[2];
    double qx = sole_r[0] - px, qy = sole_r[1] - py, qz = sole_r[2];
    double inv = w->inv_weight;
    if (extra != NULL) { /* what the lab preset's reward reads: see run_lab */
        double e[EXTRA] = {cx, cy, cz, cvx, cvy, cvz, sole_l[0], sole_l[1], sole_l[2], sole_r[0], sole_r[1], sole_r[2],
                           torso->frame_orn[0], torso->frame_orn[1], torso->frame_orn[2], torso->frame_orn[3],
                           porn[0], porn[1], porn[2], porn[3], fl, fr};
        memcpy(extra, e, sizeof e);
    }
    for (int j = 0; j < NJ; j++) {
        row[j] = w->q[j];
        row[NJ + j] = w->qd[j];
    }
    double *r = row + 2 * NJ;
    r[0] = c_ * bvx + s_ * bvy;
    r[1] = -s_ * bvx + c_ * bvy;
    r[2] = bvz;
    r[3] = c_ * wx + s_ * wy;
    r[4] = -s_ * wx + c_ * wy;
    r[5] = wz;
    r[6] = rpy[0];
    r[7] = rpy[1];
    r[8] = c_ * cvx + s_ * cvy;
    r[9] = -s_ * cvx + c_ * cvy;
    r[10] = cvz;
    r[11] = c_ * rx + s_ * ry;
    r[12] = -s_ * rx + c_ * ry;
    r[13] = cz - pz;
    r[14] = fl * inv;
    r[15] = fr * inv;
    r[16] = c_ * tx + s_ * ty;
    r[17] = -s_ * tx + c_ * ty;
    r[18] = tz - pz;
    r[19] = c_ * lx + s_ * ly;
    r[20] = -s_ * lx + c_ * ly;
    r[21] = lz - pz;
    r[22] = c_ * qx + s_ * qy;
    r[23] = -s_ * qx + c_ * qy;
    r[24] = qz - pz;
}
#define ROW 47

static int read_joints(World *w, Status st) { /* q, qd of the actuated joints from a state status */
    struct JointSensorState s;
    for (int j = 0; j < NJ; j++) {
        if (!b3.joint_state(w->c, st, w->joints[j], &s))
            return 0;
        w->q[j] = s.q;
        w->qd[j] = s.qd;
    }
    return 1;
}

/* One sensing instant: the state (with link velocities and forward kinematics) and the contacts.
 * Writes the observation row and the feet's normal forces; when ``build``, also returns the
 * readings of ValkyrieSim.grab as its tuple (else a new reference to None). NULL on error. */
static PyObject *sense_now(World *w, double *row, double *f_left, double *f_right, int build, double *extra) {
    Command cmd = b3.state_init(w->c, w->body);
    b3.state_link_velocity(cmd, 1);
    b3.state_forward_kinematics(cmd, 1);
    Status st = b3.submit(w->c, cmd);
    if (b3.status_type(st) != STATUS_ACTUAL_STATE) {
        PyErr_SetString(PyExc_RuntimeError, "the state request failed");
        return NULL;
    }
    const double *Q, *U;
    b3.actual_state(st, NULL, NULL, NULL, NULL, &Q, &U, NULL);
    struct JointSensorState js[NJ];
    struct LinkState ls[MAX_LINKS];
    for (int j = 0; j < NJ; j++) {
        if (!b3.joint_state(w->c, st, w->joints[j], &js[j])) {
            PyErr_SetString(PyExc_RuntimeError, "a joint state could not be read");
            return NULL;
        }
        w->q[j] = js[j].q;
        w->qd[j] = js[j].qd;
    }
    for (int i = 0; i < w->n_links; i++) {
        if (!b3.link_state(w->c, st, w->links[i], &ls[i])) {
            PyErr_SetString(PyExc_RuntimeError, "a link state could not be read");
            return NULL;
        }
    }
    /* contacts between the robot and the plane, from the last step */
    Command cc = b3.contacts_init(w->c);
    b3.contacts_body_a(cc, w->body);
    b3.contacts_body_b(cc, w->plane);
    if (b3.status_type(b3.submit(w->c, cc)) != STATUS_CONTACTS) {
        PyErr_SetString(PyExc_RuntimeError, "the contact request failed");
        return NULL;
    }
    struct ContactInformation info;
    b3.contacts(w->c, &info);
    double fl = 0.0, fr = 0.0;
    for (int k = 0; k < info.n; k++) { /* the order of ValkyrieSim.grab's sums */
        if (info.points[k].link_a == w->left)
            fl += info.points[k].normal_force;
        else
            fr += info.points[k].normal_force;
    }
    *f_left = fl;
    *f_right = fr;
    observation_row(w, Q, U, ls, fl, fr, row, extra);
    if (!build)
        Py_RETURN_NONE;

    PyObject *jt = PyTuple_New(NJ);
    for (int j = 0; jt != NULL && j < NJ; j++) {
        PyObject *items[4] = {PyFloat_FromDouble(js[j].q), PyFloat_FromDouble(js[j].qd), doubles(js[j].reaction, 6),
                              PyFloat_FromDouble(js[j].motor)};
        PyObject *t = tuple_of(4, items);
        if (t == NULL)
            Py_CLEAR(jt);
        else
            PyTuple_SET_ITEM(jt, j, t);
    }
    PyObject *base = pair(doubles(Q, 3), doubles(Q + 3, 4));
    PyObject *vel = pair(doubles(U, 3), doubles(U + 3, 3));
    PyObject *lt = PyTuple_New(w->n_links);
    for (int i = 0; lt != NULL && i < w->n_links; i++) {
        const struct LinkState *l = &ls[i];
        PyObject *items[8] = {doubles(l->pos, 3),          doubles(l->orn, 4),       doubles(l->inertial_pos, 3),
                              doubles(l->inertial_orn, 4), doubles(l->frame_pos, 3), doubles(l->frame_orn, 4),
                              doubles(l->v, 3),            doubles(l->w, 3)};
        PyObject *t = tuple_of(8, items);
        if (t == NULL)
            Py_CLEAR(lt);
        else
            PyTuple_SET_ITEM(lt, i, t);
    }
    PyObject *contacts = PyTuple_New(info.n);
    for (int k = 0; contacts != NULL && k < info.n; k++) {
        const struct ContactPoint *c = &info.points[k];
        PyObject *items[14] = {
            PyLong_FromLong(c->flags),           PyLong_FromLong(c->body_a),       PyLong_FromLong(c->body_b),
            PyLong_FromLong(c->link_a),          PyLong_FromLong(c->link_b),       doubles(c->pos_a, 3),
            doubles(c->pos_b, 3),                doubles(c->normal_b, 3),          PyFloat_FromDouble(c->distance),
            PyFloat_FromDouble(c->normal_force), PyFloat_FromDouble(c->friction1), doubles(c->dir1, 3),
            PyFloat_FromDouble(c->friction2),    doubles(c->dir2, 3)};
        PyObject *t = tuple_of(14, items);
        if (t == NULL)
            Py_CLEAR(contacts);
        else
            PyTuple_SET_ITEM(contacts, k, t);
    }
    PyObject *items[7] = {jt, base, vel, lt, contacts, PyFloat_FromDouble(fl), PyFloat_FromDouble(fr)};
    return tuple_of(7, items);
}

static int fill(PyObject *seq, double *out, Py_ssize_t n, const char *name) {
    PyObject *fast = PySequence_Fast(seq, name);
    if (fast == NULL)
        return 0;
    if (PySequence_Fast_GET_SIZE(fast) != n) {
        PyErr_Format(PyExc_ValueError, "%s must have %zd entries, got %zd", name, n, PySequence_Fast_GET_SIZE(fast));
        Py_DECREF(fast);
        return 0;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(fast, i));
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(fast);
            return 0;
        }
    }
    Py_DECREF(fast);
    return 1;
}

static int fill_ints(PyObject *seq, int *out, Py_ssize_t n, const char *name) {
    double tmp[MAX_LINKS];
    if (n > MAX_LINKS) {
        PyErr_Format(PyExc_ValueError, "%s: at most %d entries", name, MAX_LINKS);
        return 0;
    }
    if (!fill(seq, tmp, n, name))
        return 0;
    for (Py_ssize_t i = 0; i < n; i++)
        out[i] = (int)tmp[i];
    return 1;
}

static World worlds[MAX_SLOTS];

/* The world of a slot that configure() has set up, else NULL with the error set. */
static World *configured_world(int slot) {
    if (slot_client(slot) == NULL)
        return NULL;
    if (worlds[slot].c != slots[slot]) {
        PyErr_Format(PyExc_RuntimeError, "slot %d is not configured", slot);
        return NULL;
    }
    return &worlds[slot];
}

/* configure(slot, body, plane, joints, u_index, links, left, right, torso, mass_fraction, to_urdf_pos,
 *           to_urdf_orn, sole, inv_weight): the world of a slot, fixed for its life.
 * joints: the 11 actuated joint indices; u_index: their velocity indices (getJointInfo's uIndex);
 * links: every link index, in order (mass_fraction has one more entry: the base first); left,
 * right, torso: link indices; to_urdf_*: the pelvis URDF frame in the base inertial frame; sole:
 * the sole's offset in the foot frame (m); inv_weight: 1 / (m g) (1/N). */
static PyObject *configure(PyObject *self, PyObject *args) {
    int slot, body, plane, left, right, torso;
    PyObject *joints, *u_index, *links, *mf, *pos, *orn, *sole;
    double inv_weight;
    if (!PyArg_ParseTuple(args, "iiiOOOiiiOOOOd", &slot, &body, &plane, &joints, &u_index, &links, &left, &right,
                          &torso, &mf, &pos, &orn, &sole, &inv_weight))
        return NULL;
    World w;
    w.c = slot_client(slot);
    if (w.c == NULL)
        return NULL;
    w.body = body;
    w.plane = plane;
    w.left = left;
    w.right = right;
    w.torso = torso;
    w.inv_weight = inv_weight;
    w.n_links = (int)PySequence_Size(links);
    if (w.n_links < 0)
        return NULL;
    if (!fill_ints(joints, w.joints, NJ, "joints") || !fill_ints(u_index, w.u_index, NJ, "u_index") ||
        !fill_ints(links, w.links, w.n_links, "links") || !fill(mf, w.mass_fraction, w.n_links + 1, "mass_fraction") ||
        !fill(pos, w.to_urdf_pos, 3, "to_urdf_pos") || !fill(orn, w.to_urdf_orn, 4, "to_urdf_orn") ||
        !fill(sole, w.sole, 3, "sole"))
        return NULL;
    if (left >= w.n_links || right >= w.n_links || torso >= w.n_links || left < 0 || right < 0 || torso < 0) {
            PyErr_SetString(PyExc_ValueError, "left, right and torso must be link indices in links");
            return NULL;
        }
    worlds[slot] = w;
    Py_RETURN_NONE;
}

/* q, qd of the world's joints from js, pybullet's 11 joint-state tuples; 0 with the error set. */
static int read_js(World *w, PyObject *js_o) {
    if (PySequence_Size(js_o) != NJ) {
        PyErr_SetString(PyExc_ValueError, "js must hold 11 joint states");
        return 0;
    }
    for (int j = 0; j < NJ; j++) {
        PyObject *s = PySequence_GetItem(js_o, j);
        if (s == NULL)
            return 0;
        PyObject *a = PySequence_GetItem(s, 0), *b = PySequence_GetItem(s, 1);
        Py_DECREF(s);
        w->q[j] = a ? PyFloat_AsDouble(a) : 0.0;
        w->qd[j] = b ? PyFloat_AsDouble(b) : 0.0;
        Py_XDECREF(a);
        Py_XDECREF(b);
        if (PyErr_Occurred())
            return 0;
    }
    return 1;
}

/* run(slot, refs, kp, kd, tau_max, kd_table, stance_force_n, js, sense_at, rows, forces)
 *   -> (power, kd, readings)
 * One policy step: a physics step per row of refs (an n x 11 float64 buffer), the PD from the
 * joint states of the step before (js, pybullet's tuples, before the first). kp, kd, tau_max: 11
 * floats; kd_table: 4 x 11 floats, the damping with neither, the left, the right, both feet loaded
 * above stance_force_n (N), switched at each sensing step; sense_at: n booleans. At the i-th
 * sensing step, rows[i] gets the 47 raw observation values and forces[i] the (left, right) normal
 * forces (N). power: the sum over steps of sum_j |tau_j qdot_j| (W); kd: the damping after the
 * last step; readings: the tuple of ValkyrieSim.grab at the last sensing step. */
static PyObject *run(PyObject *self, PyObject *args) {
    int slot;
    PyObject *kp_o, *kd_o, *table_o, *tau_o, *js_o, *sense_o;
    Py_buffer refs, rows, forces;
    double thr;
    if (!PyArg_ParseTuple(args, "iy*OOOOdOOw*w*", &slot, &refs, &kp_o, &kd_o, &tau_o, &table_o, &thr, &js_o, &sense_o,
                          &rows, &forces))
        return NULL;
    PyObject *result = NULL, *last = NULL, *sense = NULL;
    double kp[NJ], kd[NJ], table[4 * NJ], tau_max[NJ], tau[NJ];
    World *w = configured_world(slot);
    if (w == NULL)
        goto done;
    Py_ssize_t n = refs.len / (Py_ssize_t)(NJ * sizeof(double));
    if (refs.len != n * (Py_ssize_t)(NJ * sizeof(double)) || n == 0) {
        PyErr_SetString(PyExc_ValueError, "refs must be a C-contiguous float64 buffer of n >= 1 rows of 11");
        goto done;
    }
    if (!fill(kp_o, kp, NJ, "kp") || !fill(kd_o, kd, NJ, "kd") || !fill(table_o, table, 4 * NJ, "kd_table") ||
        !fill(tau_o, tau_max, NJ, "tau_max"))
        goto done;
    sense = PySequence_Fast(sense_o, "sense_at");
    if (sense == NULL)
        goto done;
    if (PySequence_Fast_GET_SIZE(sense) != n) {
        PyErr_Format(PyExc_ValueError, "sense_at must have %zd entries (one per row of refs)", n);
        goto done;
    }
    Py_ssize_t n_sense = 0, last_sense = -1;
    for (Py_ssize_t k = 0; k < n; k++) {
        int on = PyObject_IsTrue(PySequence_Fast_GET_ITEM(sense, k));
        if (on < 0)
            goto done;
        if (on) {
            n_sense++;
            last_sense = k;
        }
    }
    if (rows.len < n_sense * ROW * (Py_ssize_t)sizeof(double) ||
        forces.len < n_sense * 2 * (Py_ssize_t)sizeof(double)) {
        PyErr_Format(PyExc_ValueError, "rows must hold %zd x 47 and forces %zd x 2 float64", n_sense, n_sense);
        goto done;
    }
    if (!read_js(w, js_o))
        goto done;
    const double *ref = (const double *)refs.buf;
    double *row = (double *)rows.buf, *force = (double *)forces.buf;
    double power = 0.0;
    Client c = w->c;
    for (Py_ssize_t k = 0; k < n; k++, ref += NJ) {
        double p = 0.0;
        Command cmd = b3.control_init(c, w->body, CONTROL_TORQUE);
        for (int j = 0; j < NJ; j++) {
            double u = kp[j] * (ref[j] - w->q[j]) - kd[j] * w->qd[j];
            tau[j] = u > tau_max[j] ? tau_max[j] : (u < -tau_max[j] ? -tau_max[j] : u);
            p += fabs(tau[j] * w->qd[j]);
            b3.set_force(cmd, w->u_index[j], tau[j]);
        }
        power += p;
        b3.submit(c, cmd);
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        Status stepped = b3.submit(c, b3.step_init(c));
        clock_gettime(CLOCK_MONOTONIC, &t1);
        step_seconds += (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
        if (b3.status_type(stepped) != STATUS_STEPPED) {
            PyErr_SetString(PyExc_RuntimeError, "stepSimulation failed");
            goto done;
        }
        if (PyObject_IsTrue(PySequence_Fast_GET_ITEM(sense, k))) {
            PyObject *g = sense_now(w, row, force, force + 1, k == last_sense, NULL);
            if (g == NULL)
                goto done;
            if (k == last_sense)
                last = g;
            else
                Py_DECREF(g);
            memcpy(kd, table + NJ * ((force[0] > thr) + 2 * (force[1] > thr)), sizeof kd);
            row += ROW;
            force += 2;
        } else {
            Status st = b3.submit(c, b3.state_init(c, w->body));
            if (b3.status_type(st) != STATUS_ACTUAL_STATE || !read_joints(w, st)) {
                PyErr_SetString(PyExc_RuntimeError, "the joint states could not be read");
                goto done;
            }
        }
    }
    if (last == NULL) {
        Py_INCREF(Py_None);
        last = Py_None;
    }
    PyObject *items[3] = {PyFloat_FromDouble(power), doubles(kd, NJ), last};
    last = NULL;
    result = tuple_of(3, items);
done:
    PyBuffer_Release(&refs);
    PyBuffer_Release(&rows);
    PyBuffer_Release(&forces);
    Py_XDECREF(sense);
    Py_XDECREF(last);
    return result;
}

/* run_lab(slot, refs, kp, kd, tau_max, v_max, hold, velocity_motor, kalman, kf, js, rows, extras)
 *   -> (power, readings)
 * One action of the lab preset (vpush_lib.envs.lab.LabPushEnv.step without a push): for each row of
 * refs (n x 11 float64, the cubic's PD references), the scalar Kalman update of the last joint
 * readings (kalman = (Q_q, R_q, Q_qd, R_qd, enabled); kf: a 4 x 11 float64 buffer, x_q, P_q, x_qd,
 * P_qd, updated in place), the torque clip(K_p (ref - q_hat) - K_d qdot_hat, +-tau_max) applied as a
 * velocity motor (target sign(tau) v_max, maximum force |tau|, velocity gain 1: pybullet's
 * setJointMotorControlArray) or as a torque, hold physics steps, then the readings of
 * ValkyrieSim.grab: rows[k] gets the 47 raw observation values, extras[k] the EXTRA values of
 * observation_row. The same requests and arithmetic, in the same order, as the Python loop (the
 * numpy expressions of ScalarKalman and LabPushEnv.pd_torque), hence the same doubles. js: the joint
 * states before the first tick (pybullet's tuples). power: sum over ticks of sum_j |tau_j qdot_j|
 * with qdot after the tick; readings: the tuple of ValkyrieSim.grab after the last tick. */
static PyObject *run_lab(PyObject *self, PyObject *args) {
    int slot, hold, motor;
    PyObject *kp_o, *kd_o, *tau_o, *vmax_o, *kal_o, *js_o;
    Py_buffer refs, kfb, rows, extras;
    if (!PyArg_ParseTuple(args, "iy*OOOOipOw*Ow*w*", &slot, &refs, &kp_o, &kd_o, &tau_o, &vmax_o, &hold, &motor,
                          &kal_o, &kfb, &js_o, &rows, &extras))
        return NULL;
    PyObject *result = NULL, *last = NULL;
    double kp[NJ], kd[NJ], tau_max[NJ], v_max[NJ], kal[5], tau[NJ];
    World *w = configured_world(slot);
    if (w == NULL)
        goto done;
    Py_ssize_t n = refs.len / (Py_ssize_t)(NJ * sizeof(double));
    if (refs.len != n * (Py_ssize_t)(NJ * sizeof(double)) || n == 0) {
        PyErr_SetString(PyExc_ValueError, "refs must be a C-contiguous float64 buffer of n >= 1 rows of 11");
        goto done;
    }
    if (!fill(kp_o, kp, NJ, "kp") || !fill(kd_o, kd, NJ, "kd") || !fill(tau_o, tau_max, NJ, "tau_max") ||
        !fill(vmax_o, v_max, NJ, "v_max") || !fill(kal_o, kal, 5, "kalman"))
        goto done;
    if (hold < 1) {
        PyErr_SetString(PyExc_ValueError, "hold must be >= 1 physics step");
        goto done;
    }
    if (kfb.len != 4 * NJ * (Py_ssize_t)sizeof(double) || rows.len < n * ROW * (Py_ssize_t)sizeof(double) ||
        extras.len < n * EXTRA * (Py_ssize_t)sizeof(double)) {
        PyErr_Format(PyExc_ValueError, "kf must be 4 x 11, rows %zd x 47 and extras %zd x %d float64", n, n, EXTRA);
        goto done;
    }
    if (!read_js(w, js_o))
        goto done;
    double *xq = (double *)kfb.buf, *pq = xq + NJ, *xqd = xq + 2 * NJ, *pqd = xq + 3 * NJ;
    const double *ref = (const double *)refs.buf;
    double *row = (double *)rows.buf, *extra = (double *)extras.buf;
    double power = 0.0, f_l, f_r;
    Client c = w->c;
    for (Py_ssize_t k = 0; k < n; k++, ref += NJ, row += ROW, extra += EXTRA) {
        double qh[NJ], qdh[NJ];
        for (int j = 0; j < NJ; j++) {
            if (kal[4] != 0.0) { /* ScalarKalman.__call__: P = P + Q; K = P / (P + R); x = x + K (z - x); P = (1 - K) P */
                double P = pq[j] + kal[0], K = P / (P + kal[1]);
                xq[j] = xq[j] + K * (w->q[j] - xq[j]);
                pq[j] = (1.0 - K) * P;
                P = pqd[j] + kal[2];
                K = P / (P + kal[3]);
                xqd[j] = xqd[j] + K * (w->qd[j] - xqd[j]);
                pqd[j] = (1.0 - K) * P;
                qh[j] = xq[j];
                qdh[j] = xqd[j];
            } else {
                qh[j] = w->q[j];
                qdh[j] = w->qd[j];
            }
            double u = kp[j] * (ref[j] - qh[j]) - kd[j] * qdh[j]; /* np.clip: maximum, then minimum */
            u = u < -tau_max[j] ? -tau_max[j] : u;
            tau[j] = u > tau_max[j] ? tau_max[j] : u;
        }
        for (int h = 0; h < hold; h++) {
            /* a velocity motor holds until the next command; a torque lasts one physics step */
            if (h == 0 || !motor) {
                Command cmd = b3.control_init(c, w->body, motor ? CONTROL_VELOCITY : CONTROL_TORQUE);
                for (int j = 0; j < NJ; j++) {
                    if (motor) {
                        double sign = tau[j] > 0.0 ? 1.0 : (tau[j] < 0.0 ? -1.0 : 0.0);
                        b3.set_velocity(cmd, w->u_index[j], sign * v_max[j]);
                        b3.set_kd(cmd, w->u_index[j], 1.0);
                        b3.set_max_force(cmd, w->u_index[j], fabs(tau[j]));
                    } else {
                        b3.set_force(cmd, w->u_index[j], tau[j]);
                    }
                }
                b3.submit(c, cmd);
            }
            struct timespec t0, t1;
            clock_gettime(CLOCK_MONOTONIC, &t0);
            Status stepped = b3.submit(c, b3.step_init(c));
            clock_gettime(CLOCK_MONOTONIC, &t1);
            step_seconds += (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
            if (b3.status_type(stepped) != STATUS_STEPPED) {
                PyErr_SetString(PyExc_RuntimeError, "stepSimulation failed");
                goto done;
            }
        }
        PyObject *g = sense_now(w, row, &f_l, &f_r, k == n - 1, extra);
        if (g == NULL)
            goto done;
        if (k == n - 1)
            last = g;
        else
            Py_DECREF(g);
        double p = 0.0; /* the Python loop's sum(map(abs, map(mul, tau, qdot))) */
        for (int j = 0; j < NJ; j++)
            p += fabs(tau[j] * w->qd[j]);
        power += p;
    }
    PyObject *items[2] = {PyFloat_FromDouble(power), last};
    last = NULL;
    result = tuple_of(2, items);
done:
    PyBuffer_Release(&refs);
    PyBuffer_Release(&kfb);
    PyBuffer_Release(&rows);
    PyBuffer_Release(&extras);
    Py_XDECREF(last);
    return result;
}

/* aabb_bottoms(slot, links) -> the lowest z (m) of each link's world AABB (-1: the base), from one
 * request (pybullet.getAABB makes one per link). */
static PyObject *aabb_bottoms(PyObject *self, PyObject *args) {
    int slot;
    PyObject *links;
    if (!PyArg_ParseTuple(args, "iO", &slot, &links))
        return NULL;
    World *w = configured_world(slot);
    if (w == NULL)
        return NULL;
    int ids[MAX_LINKS];
    Py_ssize_t n = PySequence_Size(links);
    if (n < 0 || !fill_ints(links, ids, n, "links"))
        return NULL;
    Status st = b3.submit(w->c, b3.collision_init(w->c, w->body));
    if (b3.status_type(st) != STATUS_COLLISION) {
        PyErr_SetString(PyExc_RuntimeError, "the collision information request failed");
        return NULL;
    }
    double lo[MAX_LINKS];
    for (Py_ssize_t i = 0; i < n; i++) {
        double mn[3], mx[3];
        if (!b3.aabb(st, ids[i], mn, mx)) {
            PyErr_Format(PyExc_ValueError, "link %d has no AABB", ids[i]);
            return NULL;
        }
        lo[i] = mn[2];
    }
    return doubles(lo, (int)n);
}

/* step_time(reset) -> seconds spent in stepSimulation by run() since the last reset. */
static PyObject *step_time(PyObject *self, PyObject *args) {
    int reset = 0;
    if (!PyArg_ParseTuple(args, "|p", &reset))
        return NULL;
    double s = step_seconds;
    if (reset)
        step_seconds = 0.0;
    return PyFloat_FromDouble(s);
}

static PyMethodDef methods[] = {
    {"step_time", step_time, METH_VARARGS, "step_time(reset=False) -> s: wall time inside stepSimulation in run()."},
    {"bind", bind, METH_VARARGS, "bind(pybullet_path, api_version): look up pybullet's C API in its loaded module."},
    {"claim", claim, METH_NOARGS, "claim() -> slot: the client the last loadPlugin gave, its bodies synced."},
    {"aabb_bottoms", aabb_bottoms, METH_VARARGS, "aabb_bottoms(slot, links) -> the lowest z of each link's AABB."},
    {"configure", configure, METH_VARARGS, "configure(slot, ...): the world of a slot (see the source)."},
    {"run", run, METH_VARARGS, "run(...) -> (power, kd, readings): one policy step of the torque PD (see the source)."},
    {"run_lab", run_lab, METH_VARARGS, "run_lab(...) -> (power, readings): one action of the lab preset (see the source)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "pdloop",
                                    "The 500 Hz torque PD and its sensing in compiled code (a pybullet plugin).", -1,
                                    methods};

PyMODINIT_FUNC PyInit_pdloop(void) { return PyModule_Create(&module); }
