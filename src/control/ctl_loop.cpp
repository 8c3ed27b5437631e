// ctl_loop.cpp: the closed-loop stages (pure cores of tau1, tau8, tau9), shared
// by dbw-sim and dbw-gatewayd. See ctl.h "closed-loop stages".
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>

#include "control/ctl.h"
#include "control/ctl_internal.hpp"

namespace
{

using ctl_detail::wrap_pi;

// References of the dynamic loop are computed once per tau8 call for the
// time elapsed since the horizon was made plus the dynamic horizon.
constexpr int kDynRefMax = 4 * CTL_HORIZON_MAX;

bool fin(double v)
{
    return std::isfinite(v);
}

dbw_status_t check_loop_config(const ctl_loop_config *c, const ctl_vehicle_params *vp,
                               dbw_error *err)
{
    const long long ctl = ctl_detail::enum_raw(c->controller); // any int from C
    if (ctl != CTL_LOOP_LGPC && ctl != CTL_LOOP_ESSP && ctl != CTL_LOOP_PURE_PURSUIT &&
        ctl != CTL_LOOP_STANLEY && ctl != CTL_LOOP_MPC)
        return dbw_error_set(err, DBW_E_RANGE,
                             "controller = %lld must be lgpc (0), essp (1), pure_pursuit (2), "
                             "stanley (3) or mpc (4)",
                             ctl);
    if (!fin(c->kin_period_s) || c->kin_period_s <= 0.0 || c->kin_period_s > 1.0)
        return dbw_error_set(err, DBW_E_RANGE, "kin_period_s = %g must be in (0, 1]",
                             c->kin_period_s);
    if (!fin(c->kin_sample_s) || c->kin_sample_s < c->kin_period_s * (1.0 - 1e-9) ||
        c->kin_sample_s > 1.0)
        return dbw_error_set(err, DBW_E_RANGE,
                             "kin_sample_s = %g must be in [kin_period_s = %g, 1]", c->kin_sample_s,
                             c->kin_period_s);
    if (!fin(c->dyn_period_s) || c->dyn_period_s <= 0.0 ||
        c->dyn_period_s > c->kin_period_s * (1.0 + 1e-9))
        return dbw_error_set(err, DBW_E_RANGE,
                             "dyn_period_s = %g must be in (0, kin_period_s = %g]", c->dyn_period_s,
                             c->kin_period_s);
    if (c->dyn_sample_s != 0.0) {
        double q = c->dyn_sample_s / c->dyn_period_s;
        if (!fin(c->dyn_sample_s) || c->dyn_sample_s < 0.0 || q < 1.0 - 1e-9 ||
            std::fabs(q - std::round(q)) > 1e-6 || c->dyn_sample_s > 1.0)
            return dbw_error_set(err, DBW_E_RANGE,
                                 "dyn_sample_s = %g must be 0 or a whole multiple of "
                                 "dyn_period_s = %g (<= 1 s)",
                                 c->dyn_sample_s, c->dyn_period_s);
    }
    if (!fin(c->speed_period_s) || c->speed_period_s <= 0.0 || c->speed_period_s > 1.0)
        return dbw_error_set(err, DBW_E_RANGE, "speed_period_s = %g must be in (0, 1]",
                             c->speed_period_s);
    if (!fin(c->redesign_tol_m_s) || c->redesign_tol_m_s <= 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "redesign_tol_m_s = %g must be > 0",
                             c->redesign_tol_m_s);
    if (!fin(c->speed_min_m_s) || c->speed_min_m_s <= 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "speed_min_m_s = %g must be > 0", c->speed_min_m_s);
    dbw_status_t lst = ctl_lookahead_check(&c->lookahead, err);
    if (lst != DBW_OK)
        return lst;
    if (c->delay_comp && c->controller == CTL_LOOP_ESSP)
        return dbw_error_set(err, DBW_E_RANGE,
                             "delay_comp = 1 is implemented for controller lgpc only "
                             "(ctl_essp has no steering-drive model)");
    if (c->delay_comp &&
        (c->controller == CTL_LOOP_PURE_PURSUIT || c->controller == CTL_LOOP_STANLEY))
        return dbw_error_set(err, DBW_E_RANGE,
                             "delay_comp = 1 is implemented for controller lgpc only (%s is a "
                             "geometric law without a prediction to compensate in)",
                             c->controller == CTL_LOOP_STANLEY ? "stanley" : "pure_pursuit");
    if (c->delay_comp && c->controller == CTL_LOOP_MPC)
        return dbw_error_set(err, DBW_E_RANGE,
                             "delay_comp = 1 is for controller lgpc: mpc models the steering "
                             "drive with its own pmpc.drive_model");
    if (c->delay_comp && c->kin_sample_s > c->kin_period_s * (1.0 + 1e-9) &&
        std::lround(vp->steer_delay_s / c->kin_sample_s) >= 1)
        return dbw_error_set(err, DBW_E_RANGE,
                             "delay_comp = 1 with kin_sample_s = %g > kin_period_s = %g needs a "
                             "steering delay under half a sample (steer_delay_s = %g): the "
                             "command ring advances one model sample per call",
                             c->kin_sample_s, c->kin_period_s, vp->steer_delay_s);
    if (c->cascade != 0 && c->cascade != 1)
        return dbw_error_set(err, DBW_E_RANGE, "cascade = %d must be 0 or 1", c->cascade);
    return ctl_vehicle_validate(vp, err);
}

} // namespace

struct ctl_kin_stage {
    ctl_loop_config cfg;
    ctl_vehicle_params vp;
    const ctl_path *path;
    ctl_path_tracker tr;
    ctl_lgpc_law *law;
    ctl_lgpc *lgpc;
    ctl_essp *essp;
    ctl_pmpc *pmpc;
    ctl_lgpc_config lcfg;
    ctl_essp_config ecfg;
    ctl_pursuit_config pcfg;
    ctl_stanley_config scfg;
    ctl_path_tracker tr_rear; // pure pursuit: projection of the rear axle
    int n2;                   // reference points per sample
    double prev_cmd;
    ctl_local_ref ref;
    ctl_pose ess_ref[CTL_HORIZON_MAX + 1];
    double ess_steer[CTL_HORIZON_MAX];
    ctl_kin_horizon hz;
    ctl_lgpc_output lout;
    ctl_essp_output eout;
    ctl_pursuit_output pout;
    ctl_stanley_output sout;
    ctl_pmpc_output mout;
};

// Entries of the held-command horizon of the geometric baselines (3 s at the
// default T = 0.1 s, as the LGPC's N2 = 30).
constexpr int kGeoHorizon = 30;

static const char *controller_name(ctl_loop_controller c)
{
    switch (c) {
    case CTL_LOOP_LGPC: return "lgpc";
    case CTL_LOOP_ESSP: return "essp";
    case CTL_LOOP_PURE_PURSUIT: return "pure_pursuit";
    case CTL_LOOP_STANLEY: return "stanley";
    case CTL_LOOP_MPC: return "mpc";
    }
    return "?";
}

static bool is_geometric(const ctl_loop_config &c)
{
    return c.controller == CTL_LOOP_PURE_PURSUIT || c.controller == CTL_LOOP_STANLEY;
}

struct ctl_dyn_stage {
    ctl_loop_config cfg;
    ctl_vehicle_params vp;
    ctl_dyn_config dcfg;
    ctl_dyn_schedule *sched;
    ctl_dyn *dyn;
    int n2max;
    double sample_s; // GPC sample
    int active;      // the GPC made the previous command
    double last_t;   // time of its last step
    double held_cmd;
    double beta_buf[kDynRefMax];
    double yaw_buf[kDynRefMax];
};

extern "C" {

void ctl_loop_config_default(ctl_loop_config *cfg, const ctl_vehicle_params *vp)
{
    std::memset(cfg, 0, sizeof *cfg);
    cfg->controller = CTL_LOOP_LGPC;
    cfg->cascade = 0;
    cfg->constrained = 1;
    cfg->delay_comp = 0;
    cfg->kin_period_s = 0.05;
    cfg->kin_sample_s = 0.1;
    cfg->dyn_period_s = 0.01;
    cfg->dyn_sample_s = 0.0;
    cfg->speed_period_s = 0.02;
    cfg->redesign_tol_m_s = 0.1;
    cfg->speed_min_m_s = 0.2;
    cfg->lookahead.ld0_m = 2.5;
    cfg->lookahead.k_lat = 2.0;
    cfg->lookahead.ld_min_m = 2.5;
    cfg->lookahead.ld_max_m = 6.0;
    ctl_lgpc_config_default(&cfg->lgpc, vp, cfg->kin_sample_s);
    cfg->lgpc.n2_y = 30;
    cfg->lgpc.n2_theta = 30;
    cfg->lgpc.nu = 30;
    cfg->lgpc.q_y = 1.0;
    cfg->lgpc.q_theta = 1.0;
    cfg->lgpc.r = 10.0;
    cfg->essp.n2 = 30;
    cfg->essp.nu = 30;
    cfg->essp.q_x = 1.0;
    cfg->essp.q_y = 1.0;
    cfg->essp.q_theta = 1.0;
    cfg->essp.r = 10.0;
    cfg->essp.sample_s = cfg->kin_sample_s;
    cfg->essp.qp_max_iter = 0;
    ctl_pursuit_config_default(&cfg->pursuit, vp);
    ctl_stanley_config_default(&cfg->stanley, vp);
    ctl_pmpc_config_default(&cfg->pmpc, vp, cfg->kin_period_s);
    ctl_dyn_config_default(&cfg->dyn, vp, cfg->dyn_period_s);
    cfg->dyn.n2_beta = 10;
    cfg->dyn.n2_yaw = 10;
    cfg->dyn.nu = 10;
    cfg->dyn.q_beta = 1.0;
    cfg->dyn.q_yaw = 1.0;
    cfg->dyn.r = 0.5;
    cfg->dyn.speed_min_m_s = 3.0;
    double top = vp ? vp->speed_max_m_s : 2.77;
    cfg->dyn.speed_max_m_s = top > 3.5 ? top : 3.5;
    if (cfg->dyn.grid_n <= 0)
        cfg->dyn.grid_n = 16;
}

int ctl_loop_bounds_step(const ctl_loop_config *cfg)
{
    if (!cfg)
        return 0;
    if (cfg->controller == CTL_LOOP_MPC) // its QP bounds the command unless rate_on_actual
        return !(cfg->pmpc.drive_model && cfg->pmpc.rate_on_actual);
    return cfg->controller == CTL_LOOP_LGPC || cfg->controller == CTL_LOOP_ESSP;
}

dbw_status_t ctl_kin_stage_create(const ctl_loop_config *cfg, const ctl_vehicle_params *vp,
                                  const ctl_path *path, double vf_design_m_s, ctl_kin_stage **out,
                                  dbw_error *err)
{
    if (!out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "kinematic stage: out is NULL");
    *out = nullptr;
    if (!cfg || !vp || !path)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "kinematic stage: cfg, vp or path NULL");
    dbw_status_t st = check_loop_config(cfg, vp, err);
    if (st != DBW_OK)
        return st;
    if (!fin(vf_design_m_s) || vf_design_m_s <= 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "vf_design_m_s = %g must be > 0", vf_design_m_s);

    ctl_kin_stage *k = new (std::nothrow) ctl_kin_stage;
    if (!k)
        return dbw_error_set(err, DBW_E_NOMEM, "kinematic stage: out of memory");
    std::memset(static_cast<void *>(k), 0, sizeof *k);
    k->cfg = *cfg;
    k->vp = *vp;
    k->path = path;
    const double step_max = vp->steer_rate_max_rad_s * cfg->kin_period_s;

    if (cfg->controller == CTL_LOOP_LGPC) {
        k->lcfg = cfg->lgpc;
        k->lcfg.sample_s = cfg->kin_sample_s;
        k->lcfg.length_m = vp->kin_length_m;
        k->lcfg.constrained = cfg->constrained;
        k->lcfg.steer_max_rad = vp->steer_max_rad;
        k->lcfg.steer_step_max_rad = step_max;
        k->lcfg.delay_comp = cfg->delay_comp;
        k->lcfg.steer_lag_s = vp->steer_lag_s;
        k->lcfg.steer_delay_s = vp->steer_delay_s;
        k->n2 = k->lcfg.n2_y > k->lcfg.n2_theta ? k->lcfg.n2_y : k->lcfg.n2_theta;
        k->law = ctl_lgpc_law_create();
        k->lgpc = ctl_lgpc_create();
        if (!k->law || !k->lgpc) {
            ctl_kin_stage_destroy(k);
            return dbw_error_set(err, DBW_E_NOMEM, "kinematic stage: out of memory (lgpc)");
        }
        st = ctl_lgpc_law_design(k->law, &k->lcfg, vf_design_m_s, err);
        if (st != DBW_OK) {
            ctl_kin_stage_destroy(k);
            return st;
        }
    } else if (cfg->controller == CTL_LOOP_PURE_PURSUIT) {
        k->pcfg = cfg->pursuit;
        k->pcfg.length_m = vp->kin_length_m;
        k->pcfg.steer_max_rad = vp->steer_max_rad;
        k->n2 = kGeoHorizon;
        st = ctl_pursuit_check(&k->pcfg, err);
        if (st != DBW_OK) {
            ctl_kin_stage_destroy(k);
            return st;
        }
    } else if (cfg->controller == CTL_LOOP_STANLEY) {
        k->scfg = cfg->stanley;
        k->scfg.steer_max_rad = vp->steer_max_rad;
        k->n2 = kGeoHorizon;
        st = ctl_stanley_check(&k->scfg, err);
        if (st != DBW_OK) {
            ctl_kin_stage_destroy(k);
            return st;
        }
    } else if (cfg->controller == CTL_LOOP_MPC) {
        ctl_pmpc_config pc = cfg->pmpc;
        pc.length_m = vp->kin_length_m;
        pc.steer_max_rad = vp->steer_max_rad;
        pc.steer_rate_max_rad_s = vp->steer_rate_max_rad_s;
        pc.steer_lag_s = vp->steer_lag_s;
        pc.steer_delay_s = vp->steer_delay_s;
        pc.period_s = cfg->kin_period_s;
        k->n2 = pc.n2;
        st = ctl_pmpc_create(&pc, &k->pmpc, err);
        if (st != DBW_OK) {
            ctl_kin_stage_destroy(k);
            return st;
        }
    } else {
        k->ecfg = cfg->essp;
        k->ecfg.sample_s = cfg->kin_sample_s;
        k->ecfg.constrained = cfg->constrained;
        k->ecfg.steer_max_rad = vp->steer_max_rad;
        k->ecfg.steer_step_max_rad = step_max;
        k->n2 = k->ecfg.n2;
        st = ctl_essp_create(&k->ecfg, vp, &k->essp, err);
        if (st != DBW_OK) {
            ctl_kin_stage_destroy(k);
            return st;
        }
    }
    if (k->n2 < 1 || k->n2 > CTL_HORIZON_MAX) {
        int n2 = k->n2;
        ctl_kin_stage_destroy(k);
        return dbw_error_set(err, DBW_E_RANGE, "horizon n2 = %d must be in [1, %d]", n2,
                             CTL_HORIZON_MAX);
    }
    ctl_kin_stage_reset(k, 0.0);
    *out = k;
    return DBW_OK;
}

void ctl_kin_stage_destroy(ctl_kin_stage *k)
{
    if (!k)
        return;
    ctl_lgpc_law_destroy(k->law);
    ctl_lgpc_destroy(k->lgpc);
    ctl_essp_destroy(k->essp);
    ctl_pmpc_destroy(k->pmpc);
    delete k;
}

// A (re)started path is followed from its beginning: the first projection
// searches the window around s = 0, so a closed path whose end meets its
// start never snaps to the end.
static void tracker_at_start(ctl_path_tracker *t)
{
    t->s_m = 0.0;
    t->initialised = 1;
}

void ctl_kin_stage_set_path(ctl_kin_stage *k, const ctl_path *path)
{
    k->path = path;
    tracker_at_start(&k->tr);
    tracker_at_start(&k->tr_rear);
}

void ctl_kin_stage_reset(ctl_kin_stage *k, double steer_rad)
{
    tracker_at_start(&k->tr);
    tracker_at_start(&k->tr_rear);
    if (k->lgpc)
        ctl_lgpc_reset(k->lgpc, steer_rad);
    if (k->essp)
        ctl_essp_reset(k->essp, steer_rad);
    if (k->pmpc)
        ctl_pmpc_reset(k->pmpc, steer_rad);
    k->prev_cmd = steer_rad;
    k->hz.valid = 0;
}

dbw_status_t ctl_kin_stage_redesign(ctl_kin_stage *k, double vf_m_s, dbw_error *err)
{
    if (!k)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "kinematic stage NULL");
    if (!k->law)
        return DBW_OK; // E-SSPC and mpc linearise every sample, the geometric laws have no law
    return ctl_lgpc_law_design(k->law, &k->lcfg, vf_m_s, err);
}

double ctl_kin_stage_design_speed(const ctl_kin_stage *k)
{
    return k->law ? ctl_lgpc_law_speed(k->law) : NAN;
}

dbw_status_t ctl_kin_stage_lgpc_config(const ctl_kin_stage *k, ctl_lgpc_config *out, dbw_error *err)
{
    if (!k || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "kinematic stage: NULL argument");
    if (!k->law)
        return dbw_error_set(err, DBW_E_STATE, "kinematic stage: %s has no law to design",
                             controller_name(k->cfg.controller));
    *out = k->lcfg;
    return DBW_OK;
}

dbw_status_t ctl_kin_stage_set_law(ctl_kin_stage *k, const ctl_lgpc_law *law, dbw_error *err)
{
    if (!k || !law)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "kinematic stage: NULL argument");
    if (!k->law)
        return dbw_error_set(err, DBW_E_STATE, "kinematic stage: %s has no law",
                             controller_name(k->cfg.controller));
    if (!std::isfinite(ctl_lgpc_law_speed(law)))
        return dbw_error_set(err, DBW_E_STATE, "kinematic stage: the law is not designed");
    ctl_lgpc_config c;
    ctl_lgpc_law_config(law, &c);
    if (c.n2_y != k->lcfg.n2_y || c.n2_theta != k->lcfg.n2_theta || c.nu != k->lcfg.nu ||
        c.sample_s != k->lcfg.sample_s || c.delay_comp != k->lcfg.delay_comp ||
        c.constrained != k->lcfg.constrained)
        return dbw_error_set(err, DBW_E_RANGE,
                             "kinematic stage: law designed for another configuration "
                             "(N2 %d/%d Nu %d T %g)",
                             c.n2_y, c.n2_theta, c.nu, c.sample_s);
    ctl_lgpc_law_copy(k->law, law);
    return DBW_OK;
}

// Reference robot of the E-SSPC from the Pure-Pursuit approach path: the
// same local reference points as the LGPC, back in the world frame. Pose k
// is the start of the approach arc (the vehicle, whose body axis the arc is
// tangent to); pose j >= 1 is approach point j. theta_r is the approach
// path's tangent (as the LGPC's theta reference), delta_r(j) the steering of
// model (1) that turns the tangent from point j to j + 1 over vf T:
// sin(delta_r) = L * dtheta / (vf T), clamped to the steering range.
static void essp_reference(ctl_kin_stage *k, const ctl_pose &veh, double vf)
{
    const ctl_local_ref &r = k->ref;
    const int n2 = k->n2;
    k->ess_ref[0] = veh;
    for (int j = 0; j < n2; j++) {
        ctl_pose l = {r.xL_m[j], r.yL_m[j], r.theta_rad[j]};
        ctl_local2abs(&veh, &l, &k->ess_ref[j + 1]);
        // keep the heading continuous (no wrap between consecutive poses)
        k->ess_ref[j + 1].theta_rad = veh.theta_rad + r.theta_rad[j];
    }
    const double ds = vf * k->ecfg.sample_s;
    const double smax = std::sin(k->vp.steer_max_rad);
    for (int j = 0; j < n2; j++) {
        double th0 = j == 0 ? 0.0 : r.theta_rad[j - 1];
        double th1 = r.theta_rad[j];
        double sd = ds > 1e-9 ? k->vp.kin_length_m * (th1 - th0) / ds : 0.0;
        if (sd > smax)
            sd = smax;
        if (sd < -smax)
            sd = -smax;
        k->ess_steer[j] = std::asin(sd);
    }
}

// Local-model prediction (6) of the plan for the horizon.
static void predict_horizon(ctl_kin_stage *k, double t_s, double vf, const double *plan, int n)
{
    ctl_kin_horizon &h = k->hz;
    h.valid = 1;
    h.t_s = t_s;
    h.vf_m_s = vf;
    h.kin_sample_s = k->cfg.kin_sample_s;
    h.n = n;
    ctl_pose s = {0.0, 0.0, 0.0};
    for (int j = 0; j < n; j++) {
        h.steer_rad[j] = plan[j];
        ctl_local_step(&k->vp, &s, vf, plan[j], k->cfg.kin_sample_s, &s);
        h.yL_m[j] = s.y_m;
        h.theta_rad[j] = s.theta_rad;
    }
}

// mpc: the windowed projection of the guiding point (no approach path), the
// pmpc step on its path-frame errors, the horizon from its plan: steering
// commands one per model sample, yL / theta by model (1) in the local frame
// with the modelled actual steering (the measured angle over the delay).
static dbw_status_t mpc_step(ctl_kin_stage *k, const ctl_kin_input *in, ctl_kin_output *out,
                             dbw_error *err)
{
    ctl_path_proj pr;
    dbw_status_t st = ctl_path_project(k->path, &k->tr, in->pose.x_m, in->pose.y_m, &pr);
    if (st != DBW_OK) {
        out->horizon = k->hz;
        return dbw_error_set(err, st, "path projection failed (%s)", dbw_status_name(st));
    }
    const double vf = in->vf_m_s;
    out->lateral_err_m = pr.lateral_m;
    out->heading_err_rad = wrap_pi(in->pose.theta_rad - pr.pt.heading_rad);
    out->s_m = pr.pt.s_m;
    out->curvature_1_m = pr.pt.curvature_1_m;
    out->at_end = pr.at_end;
    out->lookahead_m = 0.0;
    if (vf < k->cfg.speed_min_m_s) {
        out->held = 1;
        out->unconstrained = 1;
        double plan[1] = {k->prev_cmd};
        predict_horizon(k, in->t_s, k->cfg.speed_min_m_s, plan, 1);
        out->horizon = k->hz;
        return DBW_OK;
    }
    ctl_pmpc_input pi;
    pi.path = k->path;
    pi.s_m = pr.pt.s_m;
    pi.lateral_m = pr.lateral_m;
    pi.heading_err_rad = out->heading_err_rad;
    pi.vf_m_s = vf;
    pi.has_steer_measured = in->has_steer_measured;
    pi.steer_measured_rad = in->steer_measured_rad;
    ctl_pmpc_output &po = k->mout;
    st = ctl_pmpc_step(k->pmpc, &pi, &po, err);
    out->qp = po.qp;
    out->flops = po.flops;
    if (st != DBW_OK) {
        out->horizon = k->hz;
        return st;
    }
    const double T = po.sample_s;
    out->lookahead_m = vf * T * po.n_plan; // the horizon's length
    out->unconstrained = po.qp.unconstrained_feasible;
    ctl_kin_horizon &h = k->hz;
    h.valid = 1;
    h.t_s = in->t_s;
    h.vf_m_s = vf;
    h.kin_sample_s = T;
    h.n = po.n_plan;
    ctl_pose s = {0.0, 0.0, 0.0};
    const double da0 = in->has_steer_measured ? in->steer_measured_rad : po.steer_act_rad[0];
    constexpr int kSub = 4;
    const double hs = T / kSub;
    for (int j = 0; j < po.n_plan; j++) {
        h.steer_rad[j] = po.steer_plan_rad[j];
        for (int i = 0; i < kSub; i++) {
            double tau = j * T + (i + 0.5) * hs - po.delay_s; // time into the plan
            double da = da0;
            if (tau >= 0.0) {
                int idx = (int)std::floor(tau / T);
                da = po.steer_act_rad[idx < po.n_plan ? idx : po.n_plan - 1];
            }
            ctl_kin_step(&k->vp, &s, vf, da, hs, &s);
        }
        h.yL_m[j] = s.y_m;
        h.theta_rad[j] = s.theta_rad;
    }
    const double cmd = po.steer_rad;
    out->steer_cmd_rad = cmd;
    out->steer_step_rad = cmd - k->prev_cmd;
    k->prev_cmd = cmd;
    out->horizon = h;
    return DBW_OK;
}

dbw_status_t ctl_kin_stage_step(ctl_kin_stage *k, const ctl_kin_input *in, ctl_kin_output *out,
                                dbw_error *err)
{
    if (!k || !in || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "kinematic stage step: NULL argument");
    if (!fin(in->t_s) || !fin(in->pose.x_m) || !fin(in->pose.y_m) || !fin(in->pose.theta_rad) ||
        !fin(in->vf_m_s) || in->vf_m_s < 0.0 ||
        (in->has_steer_measured && !fin(in->steer_measured_rad)))
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "kinematic stage step: non-finite input or negative speed");
    out->steer_cmd_rad = k->prev_cmd;
    out->steer_step_rad = 0.0;
    out->held = 0;
    out->unconstrained = 0;
    out->needs_redesign = 0;
    out->flops = 0;
    std::memset(&out->qp, 0, sizeof out->qp);

    if (k->pmpc)
        return mpc_step(k, in, out, err);

    // Reference generation at the speed the controller predicts with (at
    // least speed_min so the points are spread even when crawling).
    const double vf = in->vf_m_s;
    const double vf_ref = vf > k->cfg.speed_min_m_s ? vf : k->cfg.speed_min_m_s;
    if (is_geometric(k->cfg)) {
        // the geometric laws need only the projection of the guiding point
        // (Stanley's input, and the stage's error outputs), not the LGPC's
        // approach path
        dbw_status_t pst =
            ctl_path_project(k->path, &k->tr, in->pose.x_m, in->pose.y_m, &k->ref.proj);
        if (pst != DBW_OK) {
            out->horizon = k->hz;
            return dbw_error_set(err, pst, "path projection failed (%s)", dbw_status_name(pst));
        }
        k->ref.lookahead_m = 0.0;
    } else {
        dbw_status_t rst =
            ctl_path_reference(k->path, &k->tr, &in->pose, vf_ref, k->cfg.kin_sample_s, k->n2,
                               &k->cfg.lookahead, &k->ref);
        if (rst != DBW_OK) {
            out->horizon = k->hz;
            return dbw_error_set(err, rst, "path reference failed (%s)", dbw_status_name(rst));
        }
    }
    dbw_status_t st = DBW_OK;
    out->lateral_err_m = k->ref.proj.lateral_m;
    out->heading_err_rad = wrap_pi(in->pose.theta_rad - k->ref.proj.pt.heading_rad);
    out->s_m = k->ref.proj.pt.s_m;
    out->curvature_1_m = k->ref.proj.pt.curvature_1_m;
    out->lookahead_m = k->ref.lookahead_m;
    out->at_end = k->ref.proj.at_end;

    if (vf < k->cfg.speed_min_m_s) {
        out->held = 1;
        out->unconstrained = 1;
        double plan[1] = {k->prev_cmd};
        predict_horizon(k, in->t_s, vf_ref, plan, 1);
        out->horizon = k->hz;
        return DBW_OK;
    }

    double cmd;
    if (is_geometric(k->cfg)) {
        if (k->cfg.controller == CTL_LOOP_PURE_PURSUIT) {
            st = ctl_pursuit_step(&k->pcfg, k->path, &k->tr_rear, &in->pose, vf, &k->pout, err);
            cmd = k->pout.steer_rad;
            out->flops = k->pout.flops;
            out->lookahead_m = k->pout.lookahead_m;
        } else {
            st = ctl_stanley_step(&k->scfg, &in->pose, vf, &k->ref.proj, &k->sout, err);
            cmd = k->sout.steer_rad;
            out->flops = k->sout.flops;
        }
        if (st != DBW_OK) {
            out->horizon = k->hz;
            return st;
        }
        // no steering-step bound in these laws: the drive's rate limit acts
        // (ctl_loop_bounds_step = 0)
        out->unconstrained = 1;
        // the plan for tau8: the command held over the horizon
        double plan[CTL_HORIZON_MAX];
        for (int j = 0; j < k->n2; j++)
            plan[j] = cmd;
        predict_horizon(k, in->t_s, vf, plan, k->n2);
    } else if (k->law) {
        if (!ctl_lgpc_law_valid_for(k->law, vf, k->cfg.redesign_tol_m_s))
            out->needs_redesign = 1;
        ctl_lgpc_input li;
        li.y_m = 0.0;
        li.theta_rad = 0.0;
        li.y_ref_m = k->ref.yL_m;
        li.theta_ref_rad = k->lcfg.n2_theta > 0 ? k->ref.theta_rad : nullptr;
        li.has_steer_measured = in->has_steer_measured;
        li.steer_measured_rad = in->steer_measured_rad;
        li.want_plan = 1;
        st = ctl_lgpc_step(k->lgpc, k->law, &li, &k->lout, err);
        out->qp = k->lout.qp;
        out->flops = k->lout.flops;
        if (st != DBW_OK) {
            out->horizon = k->hz;
            return st;
        }
        cmd = k->lout.steer_rad;
        out->unconstrained = k->lcfg.constrained ? k->lout.qp.unconstrained_feasible : 1;
        if (k->lout.n_plan > 0) {
            predict_horizon(k, in->t_s, vf, k->lout.steer_plan_rad, k->lout.n_plan);
        } else {
            double plan[1] = {cmd};
            predict_horizon(k, in->t_s, vf, plan, 1);
        }
    } else {
        essp_reference(k, in->pose, vf);
        ctl_essp_input ei;
        ei.vf_m_s = vf;
        ei.vehicle = in->pose;
        ei.ref = k->ess_ref;
        ei.ref_steer_rad = k->ess_steer;
        st = ctl_essp_step(k->essp, &ei, &k->eout, err);
        out->qp = k->eout.qp;
        out->flops = k->eout.flops;
        if (st != DBW_OK) {
            out->horizon = k->hz;
            return st;
        }
        cmd = k->eout.steer_rad;
        out->unconstrained = k->ecfg.constrained ? k->eout.qp.unconstrained_feasible : 1;
        // E-SSPC gives only u~(k): the plan is delta(k), then the reference
        // robot's steering delta_r(k+1 ..).
        double plan[CTL_HORIZON_MAX];
        plan[0] = cmd;
        for (int j = 1; j < k->n2; j++)
            plan[j] = k->ess_steer[j];
        predict_horizon(k, in->t_s, vf, plan, k->n2);
    }
    out->steer_cmd_rad = cmd;
    out->steer_step_rad = cmd - k->prev_cmd;
    k->prev_cmd = cmd;
    out->horizon = k->hz;
    return DBW_OK;
}

dbw_status_t ctl_dyn_stage_create(const ctl_loop_config *cfg, const ctl_vehicle_params *vp,
                                  ctl_dyn_stage **out, dbw_error *err)
{
    if (!out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "dynamic stage: out is NULL");
    *out = nullptr;
    if (!cfg || !vp)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "dynamic stage: cfg or vp NULL");
    dbw_status_t st = check_loop_config(cfg, vp, err);
    if (st != DBW_OK)
        return st;
    ctl_dyn_stage *d = new (std::nothrow) ctl_dyn_stage;
    if (!d)
        return dbw_error_set(err, DBW_E_NOMEM, "dynamic stage: out of memory");
    std::memset(static_cast<void *>(d), 0, sizeof *d);
    d->cfg = *cfg;
    d->vp = *vp;
    d->dcfg = cfg->dyn;
    d->sample_s = cfg->dyn_sample_s > 0.0 ? cfg->dyn_sample_s : cfg->dyn_period_s;
    d->dcfg.sample_s = d->sample_s;
    d->dcfg.constrained = cfg->constrained;
    d->dcfg.steer_max_rad = vp->steer_max_rad;
    d->dcfg.steer_step_max_rad = vp->steer_rate_max_rad_s * d->sample_s;
    d->n2max = d->dcfg.n2_beta > d->dcfg.n2_yaw ? d->dcfg.n2_beta : d->dcfg.n2_yaw;
    if (cfg->cascade) {
        if (d->n2max < 1 || d->n2max > CTL_HORIZON_MAX) {
            delete d;
            return dbw_error_set(err, DBW_E_RANGE,
                                 "dynamic horizons n2_beta = %d, n2_yaw = %d must be in [1, %d]",
                                 cfg->dyn.n2_beta, cfg->dyn.n2_yaw, CTL_HORIZON_MAX);
        }
        d->sched = ctl_dyn_schedule_create();
        d->dyn = ctl_dyn_create();
        if (!d->sched || !d->dyn) {
            ctl_dyn_stage_destroy(d);
            return dbw_error_set(err, DBW_E_NOMEM, "dynamic stage: out of memory");
        }
        st = ctl_dyn_schedule_design(d->sched, &d->dcfg, vp, err);
        if (st != DBW_OK) {
            ctl_dyn_stage_destroy(d);
            return st;
        }
    }
    ctl_dyn_stage_reset(d, 0.0);
    *out = d;
    return DBW_OK;
}

void ctl_dyn_stage_destroy(ctl_dyn_stage *d)
{
    if (!d)
        return;
    ctl_dyn_schedule_destroy(d->sched);
    ctl_dyn_destroy(d->dyn);
    delete d;
}

void ctl_dyn_stage_reset(ctl_dyn_stage *d, double steer_rad)
{
    d->active = 0;
    d->held_cmd = steer_rad;
    if (d->dyn)
        ctl_dyn_reset(d->dyn, steer_rad, 0.0, 0.0);
}

dbw_status_t ctl_dyn_stage_step(ctl_dyn_stage *d, const ctl_dyn_stage_input *in,
                                ctl_dyn_stage_output *out, dbw_error *err)
{
    if (!d || !in || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "dynamic stage step: NULL argument");
    if (!fin(in->t_s) || !fin(in->speed_m_s) || !fin(in->beta_rad) || !fin(in->yaw_rate_rad_s) ||
        !fin(in->kin_steer_cmd_rad))
        return dbw_error_set(err, DBW_E_INVALID_ARG, "dynamic stage step: non-finite input");
    out->steer_cmd_rad = in->kin_steer_cmd_rad;
    out->dynamic_active = 0;
    out->stepped = 0;
    out->grid_index = -1;
    out->flops = 0;
    std::memset(&out->qp, 0, sizeof out->qp);
    const ctl_kin_horizon *h = in->horizon;
    if (!d->cfg.cascade || !h || !h->valid || h->n < 1) {
        // pass-through: with the cascade on, the GPC restarts from the
        // kinematic command (bumpless when a horizon comes back)
        if (d->cfg.cascade)
            ctl_dyn_reset(d->dyn, in->kin_steer_cmd_rad, in->beta_rad, in->yaw_rate_rad_s);
        d->active = 0;
        return DBW_OK;
    }
    int idx = ctl_dyn_schedule_index(d->sched, in->speed_m_s);
    if (idx < 0) {
        ctl_dyn_reset(d->dyn, in->kin_steer_cmd_rad, in->beta_rad, in->yaw_rate_rad_s);
        d->active = 0;
        return DBW_OK;
    }
    const double T = d->sample_s;
    if (d->active && in->t_s - d->last_t < T * (1.0 - 1e-6)) {
        // between two GPC samples: hold its command
        out->steer_cmd_rad = d->held_cmd;
        out->dynamic_active = 1;
        out->grid_index = idx;
        return DBW_OK;
    }
    double el = in->t_s - h->t_s;
    int off = el > 0.0 ? (int)std::floor(el / T + 1e-6) : 0;
    if (off > kDynRefMax - d->n2max)
        off = kDynRefMax - d->n2max;
    dbw_status_t st = ctl_dyn_refs_from_plan(&d->vp, h->vf_m_s, h->steer_rad, h->n, h->kin_sample_s,
                                             T, d->beta_buf, off + d->dcfg.n2_beta, d->yaw_buf,
                                             off + d->dcfg.n2_yaw);
    if (st != DBW_OK) {
        ctl_dyn_reset(d->dyn, in->kin_steer_cmd_rad, in->beta_rad, in->yaw_rate_rad_s);
        d->active = 0;
        return dbw_error_set(err, st, "dynamic references from the kinematic plan failed (%s)",
                             dbw_status_name(st));
    }
    ctl_dyn_input di;
    di.speed_m_s = in->speed_m_s;
    di.beta_rad = in->beta_rad;
    di.yaw_rate_rad_s = in->yaw_rate_rad_s;
    di.beta_ref_rad = d->beta_buf + off;
    di.yaw_ref_rad_s = d->yaw_buf + off;
    ctl_dyn_output dout;
    st = ctl_dyn_step(d->dyn, d->sched, &di, &dout, err);
    out->qp = dout.qp;
    out->flops = dout.flops;
    out->grid_index = dout.grid_index;
    if (st != DBW_OK) {
        ctl_dyn_reset(d->dyn, in->kin_steer_cmd_rad, in->beta_rad, in->yaw_rate_rad_s);
        d->active = 0;
        return st;
    }
    d->active = 1;
    d->last_t = in->t_s;
    d->held_cmd = dout.steer_rad;
    out->steer_cmd_rad = dout.steer_rad;
    out->dynamic_active = 1;
    out->stepped = 1;
    return DBW_OK;
}

dbw_status_t ctl_spd_stage_init(ctl_spd_stage *s, const ctl_vehicle_params *vp,
                                const ctl_speed_params *prm, double period_s, double v0_m_s,
                                dbw_error *err)
{
    if (!s || !vp)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "speed stage: s or vp NULL");
    if (!fin(period_s) || period_s <= 0.0 || period_s > 1.0)
        return dbw_error_set(err, DBW_E_RANGE, "speed stage period_s = %g must be in (0, 1]",
                             period_s);
    if (!fin(v0_m_s) || v0_m_s < 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "speed stage v0_m_s = %g must be >= 0", v0_m_s);
    dbw_status_t st = ctl_speed_init(&s->speed, vp, prm, err);
    if (st != DBW_OK)
        return st;
    ctl_speed_reset(&s->speed, v0_m_s);
    s->period_s = period_s;
    s->last_t_s = 0.0;
    s->started = 0;
    return DBW_OK;
}

dbw_status_t ctl_lookahead_check(const ctl_lookahead *pla, dbw_error *err)
{
    if (!pla)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "lookahead: NULL");
    const ctl_lookahead &la = *pla;
    if (!fin(la.ld0_m) || !fin(la.k_lat) || !fin(la.ld_min_m) || !fin(la.ld_max_m) ||
        la.ld_min_m <= 0.0 || la.ld_max_m < la.ld_min_m || la.k_lat < 0.0)
        return dbw_error_set(err, DBW_E_RANGE,
                             "lookahead (ld0_m %g, k_lat %g, ld_min_m %g, ld_max_m %g): need "
                             "0 < ld_min_m <= ld_max_m, k_lat >= 0",
                             la.ld0_m, la.k_lat, la.ld_min_m, la.ld_max_m);
    return DBW_OK;
}

dbw_status_t ctl_kin_stage_set_lookahead(ctl_kin_stage *k, const ctl_lookahead *la, dbw_error *err)
{
    if (!k)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "kin stage set_lookahead: NULL stage");
    dbw_status_t st = ctl_lookahead_check(la, err);
    if (st != DBW_OK)
        return st;
    k->cfg.lookahead = *la;
    return DBW_OK;
}

void ctl_spd_stage_reset(ctl_spd_stage *s, double v0_m_s)
{
    ctl_speed_reset(&s->speed, fin(v0_m_s) && v0_m_s > 0.0 ? v0_m_s : 0.0);
    s->last_t_s = 0.0;
    s->started = 0;
}

dbw_status_t ctl_spd_stage_step(ctl_spd_stage *s, const ctl_spd_stage_input *in,
                                ctl_speed_output *out, dbw_error *err)
{
    if (!s || !in || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "speed stage step: NULL argument");
    if (!fin(in->t_s) || !fin(in->setpoint_m_s) || !fin(in->measured_m_s) || !fin(in->s_m))
        return dbw_error_set(err, DBW_E_INVALID_ARG, "speed stage step: non-finite input");
    double dt = s->started ? in->t_s - s->last_t_s : s->period_s;
    if (!(dt > 0.0) || dt > 1.0)
        return dbw_error_set(err, DBW_E_RANGE, "speed stage step: dt = %g outside (0, 1]", dt);
    double sp = in->setpoint_m_s < 0.0 ? 0.0 : in->setpoint_m_s;
    if (in->path && ctl_path_has_speed(in->path)) {
        ctl_path_point pt;
        ctl_path_point_at(in->path, in->s_m, &pt);
        if (pt.speed_m_s < sp)
            sp = pt.speed_m_s;
    }
    if (in->at_end)
        sp = 0.0;
    ctl_speed_input si;
    si.setpoint_m_s = sp;
    si.measured_m_s = in->measured_m_s;
    si.obstacle = in->obstacle;
    si.obstacle_dist_m = in->obstacle_dist_m;
    dbw_status_t st = ctl_speed_step(&s->speed, &si, dt, out);
    if (st != DBW_OK)
        return dbw_error_set(err, st, "speed loop step failed (%s)", dbw_status_name(st));
    s->last_t_s = in->t_s;
    s->started = 1;
    return DBW_OK;
}

dbw_status_t ctl_kin_stage_last_qp(const ctl_kin_stage *k, ctl_qp_buffers *buf, ctl_qp_problem *p,
                                   dbw_error *err)
{
    if (!k || !buf || !p)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "kin stage: NULL argument");
    if (k->cfg.controller != CTL_LOOP_LGPC || !k->lgpc || !k->law)
        return dbw_error_set(err, DBW_E_STATE, "kin stage: controller %s has no LGPC QP",
                             controller_name(k->cfg.controller));
    return ctl_lgpc_last_qp(k->lgpc, k->law, buf, p, err);
}

} // extern "C"
