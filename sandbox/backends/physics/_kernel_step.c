/* The physics backend's step in C: the executed path of ``PhysicsBackend.advance``.
 *
 * Each function below is the C twin of one Python function of ``friction.py`` and
 * ``motors.py`` (named in its comment), with the same operations in the same order and
 * the same parentheses, so that it rounds exactly as the Python code does: the build
 * turns off floating-point contraction (no fused multiply-add) and the compiler's own
 * versions of sin and cos (the C library's are the ones Python's math module calls).
 * The equations, their units and their references to docs/physics.md are documented in
 * those Python functions, which stay the reference: the batch physics runs them on
 * numpy arrays, and a run without this compiled module runs them as they are.
 *
 * Units: lengths [m], velocities [m/s], yaw rates and wheel speeds [rad/s], forces [N],
 * torques [N m], voltages [V], time [s].
 */
#include <math.h>
#include <stddef.h>

/* Python's math.hypot, called back (kernel.py): CPython computes it with its own
 * algorithm, not the C library's, and the pivots must round as in bumps.py. */
static double skid_hypot(double x, double y);

/* ------------------------------------------------------------------ the sums */

/* friction.StepSums */
typedef struct {
    double fx, fy, tq, kxx, kyy, kxr, kyr, krr, belt_l, belt_r, cond_l, cond_r;
} skid_sums;

/* friction.flat_sums: the flat-ground sums, factored by track. */
static skid_sums flat_sums(const skid_ctx *c, double vx, double vy, double w, double v_left,
                           double v_right)
{
    skid_sums s = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    for (int t = 0; t < c->n_tracks; t++) {
        const double b = c->track_b[t];
        const double *samples = c->track_samples[t];
        const double ux = vx - w * b;
        const double sx = ux - (c->track_side[t] == 0 ? v_left : v_right);
        const double base = sx * sx + c->eps2;
        double x_sum = 0.0, y_sum = 0.0, ya_sum = 0.0, yaa_sum = 0.0;
        for (int k = 0; k < c->track_count[t]; k++) {
            /* (a_k, N_k mu_long, N_k mu_lat, N_k mu_lat a_k, N_k mu_lat a_k^2) */
            const double *p = samples + 5 * k;
            const double uy = vy + w * p[0];
            const double g = 1.0 / sqrt(base + uy * uy);
            x_sum = x_sum + p[1] * g;
            y_sum = y_sum + p[2] * g;
            ya_sum = ya_sum + p[3] * g;
            yaa_sum = yaa_sum + p[4] * g;
        }
        const double cr = c->track_roll[t] / sqrt(ux * ux + c->eps2);
        const double belt = x_sum * sx;
        const double ftx = -belt - cr * ux;
        s.fx = s.fx + ftx;
        s.fy = s.fy - (vy * y_sum + w * ya_sum);
        s.tq = s.tq - ((vy * ya_sum + w * yaa_sum) + b * ftx);
        const double cx = x_sum + cr;
        const double cxb = cx * b;
        s.kxx = s.kxx + cx;
        s.kyy = s.kyy + y_sum;
        s.kxr = s.kxr + cxb;
        s.kyr = s.kyr + ya_sum;
        s.krr = s.krr + (cxb * b + yaa_sum);
        if (c->track_side[t] == 0) {
            s.belt_l = belt;
            s.cond_l = x_sum;
        } else {
            s.belt_r = belt;
            s.cond_r = x_sum;
        }
    }
    return s;
}

/* friction.step_sums: every contact on its own (terrain patches, pivots on bumps). */
static skid_sums step_sums(const skid_ctx *c, double vx, double vy, double w, double v_left,
                           double v_right)
{
    skid_sums s = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    for (int k = 0; k < c->n_terms; k++) {
        /* friction.ContactTerms: (a, b, side, n_mu_long, n_mu_lat, n_roll, push_x, push_y) */
        const double *p = c->terms + 8 * k;
        const double a = p[0], b = p[1];
        const int left = p[2] == 0.0;
        const double ux = vx - w * b;
        const double uy = vy + w * a;
        const double sx = ux - (left ? v_left : v_right);
        const double g = 1.0 / sqrt(sx * sx + uy * uy + c->eps2);
        double cx = p[3] * g;
        const double cy = p[4] * g;
        const double cr = p[5] / sqrt(ux * ux + c->eps2);
        const double belt = cx * sx;
        const double fkx = p[6] - belt - cr * ux;
        const double fky = p[7] - cy * uy;
        s.fx = s.fx + fkx;
        s.fy = s.fy + fky;
        s.tq = s.tq + (a * fky - b * fkx);
        if (left) {
            s.belt_l = s.belt_l + belt;
            s.cond_l = s.cond_l + cx;
        } else {
            s.belt_r = s.belt_r + belt;
            s.cond_r = s.cond_r + cx;
        }
        cx = cx + cr;
        s.kxx = s.kxx + cx;
        s.kyy = s.kyy + cy;
        const double cxb = cx * b;
        const double cya = cy * a;
        s.kxr = s.kxr + cxb;
        s.kyr = s.kyr + cya;
        s.krr = s.krr + (cxb * b + cya * a);
    }
    return s;
}

static skid_sums sums_at(const skid_ctx *c, int general, double vx, double vy, double w,
                         double v_left, double v_right)
{
    return general ? step_sums(c, vx, vy, w, v_left, v_right)
                   : flat_sums(c, vx, vy, w, v_left, v_right);
}

/* ------------------------------------------------------------------ the motors */

/* motors.belt_row: the belt's row (h, r) of the coupled implicit step. */
static void belt_row(const skid_ctx *c, double w0, double w_est, double volts0, double mode,
                     double belt, double conductance, double *h, double *r)
{
    const double dt = c->dt;
    const double free = 1.0 - fabs(mode);
    const double stiff = c->kp + dt * c->ki;
    const double torque = c->gain * ((free * volts0 + mode * c->volts) - c->emf * w0);
    const double damping = c->gain * (free * stiff + c->emf);
    const double rg = c->radius * conductance;
    *h = c->wheel_inertia + dt * (damping + c->radius * rg);
    *r = torque + c->radius * belt + c->radius * rg * (w_est - w0);
}

/* motors.couple: fold both belt rows into the body's sums (in place). */
static void couple(const skid_ctx *c, skid_sums *s, double hl, double rl, double hr, double rr,
                   double off_l, double off_r)
{
    const double dt = c->dt, bl = c->lever_l, br = c->lever_r;
    const double gl = c->radius * s->cond_l;
    const double gr = c->radius * s->cond_r;
    const double beta_l = dt * gl * gl / hl;
    const double beta_r = dt * gr * gr / hr;
    const double push_l = gl * (dt * rl / hl + off_l);
    const double push_r = gr * (dt * rr / hr + off_r);
    s->fx = s->fx + (push_l + push_r);
    s->tq = s->tq - (push_l * bl + push_r * br);
    s->kxx = s->kxx - (beta_l + beta_r);
    s->kxr = s->kxr - (beta_l * bl + beta_r * br);
    s->krr = s->krr - (beta_l * bl * bl + beta_r * br * br);
}

/* motors.belt_speed: the belt's end-of-step speed W+ [rad/s]. */
static double belt_speed(const skid_ctx *c, double w0, double h, double r, double conductance,
                         double lever, double dx, double dw)
{
    return w0 + c->dt * ((r + c->radius * conductance * (dx - lever * dw)) / h);
}

/* motors.voltage_mode: 0 below saturation, +1 / -1 at +V_b / -V_b. */
static double voltage_mode(const skid_ctx *c, double w0, double w_new, double volts0, double prev)
{
    const double end = volts0 - (c->kp + c->dt * c->ki) * (w_new - w0);
    const double raw = 1.0 * (end > c->volts) - 1.0 * (end < -c->volts);
    return raw * (1.0 - 1.0 * (fabs(raw - prev) > 1.5));
}

/* motors.drive_begin: the step's reference W* and the loop's voltage V_0. */
static void drive_begin(const skid_ctx *c, double w, double *ref, double integral,
                        double command, double *volts)
{
    const double dt = c->dt;
    const double step_ref = c->lag * (command - *ref);
    *ref = *ref + step_ref;
    const double stiff = c->kp + dt * c->ki;
    *volts = c->emf * *ref + (c->wheel_inertia * step_ref / dt) / c->gain
             + stiff * (*ref - w) + integral;
}

/* motors.drive_end: the integral after the step, held while saturated (anti-windup);
 * the clamp is Python's min(V_b, max(-V_b, I)), ties included. */
static double drive_integral(const skid_ctx *c, double integral, double ref, double w_new,
                             double mode)
{
    const double free = 1.0 - fabs(mode);
    integral = integral + free * (c->dt * c->ki * (ref - w_new));
    const double low = -c->volts;
    const double above = integral > low ? integral : low;
    return above < c->volts ? above : c->volts;
}

/* motors.drive_end for both tracks: the integrals, and the wheels at their new speed. */
static void end_drives(skid_ctx *c)
{
    c->integral_l = drive_integral(c, c->integral_l, c->ref_l, c->wl, c->used_l);
    c->integral_r = drive_integral(c, c->integral_r, c->ref_r, c->wr, c->used_r);
    c->speed_l = c->wl;
    c->speed_r = c->wr;
}

/* friction.implicit_wrench: (M + dt K) z = F(p) - K d by elimination; returns M z. */
static void implicit_wrench(const skid_ctx *c, const skid_sums *s, double turn_x, double turn_y,
                            double turn_w, double *ox, double *oy, double *otq)
{
    const double dt = c->dt, mass = c->mass, inertia = c->inertia;
    const double fx = s->fx - (s->kxx * turn_x - s->kxr * turn_w);
    const double fy = s->fy - (s->kyy * turn_y + s->kyr * turn_w);
    const double tq = s->tq + ((s->kxr * turn_x - s->kyr * turn_y) - s->krr * turn_w);
    const double a00 = mass + dt * s->kxx;
    const double a11 = mass + dt * s->kyy;
    const double a02 = -dt * s->kxr;
    const double a12 = dt * s->kyr;
    const double a22 = inertia + dt * s->krr;
    const double p0 = a02 / a00;
    const double p1 = a12 / a11;
    const double z2 = (tq - p0 * fx - p1 * fy) / (a22 - p0 * a02 - p1 * a12);
    const double z0 = (fx - a02 * z2) / a00;
    const double z1 = (fy - a12 * z2) / a11;
    *ox = mass * z0;
    *oy = mass * z1;
    *otq = inertia * z2;
}

/* ------------------------------------------------------------------ the contacts */

static void skid_contacts(skid_ctx *c, const double *pivots, int n_pivots)
{
    /* contacts.contact_terms: every sample with its coefficients (c->mu_*), then the
     * pivots, each (side, x, y, fraction, grip, push_x, push_y) as bumps.Pivot. */
    double keep[2] = {1.0, 1.0};
    for (int i = 0; i < n_pivots; i++) {
        const double *q = pivots + 7 * i;
        keep[(int)q[0]] = 1.0 - q[3];
    }
    int k = 0;
    for (; k < c->n_samples; k++) {
        const int side = c->sample_side[k];
        const double n = c->sample_load[k] * keep[side];
        double *p = c->terms + 8 * k;
        p[0] = c->sample_x[k] - c->cg_x;
        p[1] = c->sample_y[k] - c->cg_y;
        p[2] = (double)side;
        p[3] = n * c->mu_long[k];
        p[4] = n * c->mu_lat[k];
        p[5] = n * c->roll[k];
        p[6] = 0.0;
        p[7] = 0.0;
    }
    for (int i = 0; i < n_pivots; i++, k++) {
        const double *q = pivots + 7 * i;
        const int side = (int)q[0];
        const double n = q[3] * c->side_load[side];
        const double grip = n * q[4];
        double *p = c->terms + 8 * k;
        p[0] = q[1] - c->cg_x;
        p[1] = q[2] - c->cg_y;
        p[2] = (double)side;
        p[3] = grip * c->robot_mu_long;
        p[4] = grip * c->robot_mu_lat;
        p[5] = n * c->robot_roll;
        p[6] = q[5];
        p[7] = q[6];
    }
    c->n_terms = k;
}

/* ------------------------------------------------------------------ the bumps */

/* bumps.bump_height(rho, R, h) / h for rho < R: the share q of the track's load. */
static double bump_fraction(double rho, double radius, double height)
{
    const double c = cos(0.5 * M_PI * rho / radius);
    return height * c * c / height;
}

/* bumps.bump_slope for rho < R [-]. */
static double bump_slope(double rho, double radius, double height)
{
    return 0.5 * M_PI * height / radius * sin(M_PI * rho / radius);
}

/* Python's min(hi, max(lo, x)), ties included. */
static double clamp(double x, double lo, double hi)
{
    const double above = x > lo ? x : lo;
    return above < hi ? above : hi;
}

int skid_pose(skid_ctx *c, int n_over, int terrain)
{
    /* PhysicsBackend._load_contacts for the bumps c->bumps_over[0 .. n_over): those that
     * reach a track's line (bumps.bumps_under_tracks), where each track rests on them
     * (bumps.track_pivots), the contacts (skid_contacts). Returns 1 for the general
     * sums, 0 for the flat-ground ones (no terrain and no pivot). */
    const skid_vec pos = c->get_position(c->body);
    const skid_vec rot = c->get_rotation(c->body);
    const double px = pos.x, py = pos.y, co = rot.x, si = rot.y;
    const double half = c->half_length, gauge = c->half_gauge;
    int *near = c->bumps_near;
    int n_near = 0;
    for (int i = 0; i < n_over; i++) {
        const int j = c->bumps_over[i];
        const double dx = c->bump_x[j] - px, dy = c->bump_y[j] - py;
        const double bx = co * dx + si * dy, by = co * dy - si * dx;
        const double radius = c->bump_radius[j];
        if (fabs(bx) < half + radius
            && (fabs(by - gauge) < radius || fabs(by + gauge) < radius)) {
            near[n_near++] = j;
        }
    }
    double pivots[14];
    int n_pivots = 0;
    for (int side = 0; side < 2 && n_near > 0; side++) {
        const double yline = side == 0 ? gauge : -gauge;
        int found = 0;
        double best_fraction = 0.0, best_x = 0.0, best_grip = 0.0;
        double push_x = 0.0, push_y = 0.0;
        for (int i = 0; i < n_near; i++) {
            const int j = near[i];
            const double dx = c->bump_x[j] - px, dy = c->bump_y[j] - py;
            const double bx = co * dx + si * dy, by = co * dy - si * dx;
            const double xp = clamp(bx, -half, half);
            const double ex = xp - bx, ey = yline - by;
            const double rho = skid_hypot(ex, ey);
            const double radius = c->bump_radius[j], height = c->bump_height[j];
            if (rho >= radius) {
                continue;
            }
            const double fraction = bump_fraction(rho, radius, height);
            if (!found || fraction > best_fraction) {
                found = 1;
                best_fraction = fraction;
                best_x = xp;
                best_grip = c->bump_grip[j];
            }
            if (rho > 0.0) {
                const double push = c->side_load[side] * bump_slope(rho, radius, height) / rho;
                push_x += push * ex;
                push_y += push * ey;
            }
        }
        if (found) {
            double *q = pivots + 7 * n_pivots++;
            q[0] = (double)side;
            q[1] = best_x;
            q[2] = yline;
            q[3] = best_fraction;
            q[4] = best_grip;
            q[5] = push_x;
            q[6] = push_y;
        }
    }
    if (!terrain && n_pivots == 0) {
        return 0;
    }
    skid_contacts(c, pivots, n_pivots);
    return 1;
}

/* ------------------------------------------------------------------ the step */

void skid_step(skid_ctx *c, double cmd_l, double cmd_r, int general)
{
    /* PhysicsBackend._advance_python's loop body, the same steps in order: the command
     * clipped to +-W_max, the drives' start, the implicit step and its relinearisations,
     * the force and torque, space.step, and the drives' end as if no wall or rock had
     * touched the robot (skid_retake redoes it when one did). */
    const double dt = c->dt, radius = c->radius;
    cmd_l = clamp(cmd_l, -c->wheel_max, c->wheel_max);
    cmd_r = clamp(cmd_r, -c->wheel_max, c->wheel_max);
    const double w0l = c->speed_l, w0r = c->speed_r;
    drive_begin(c, w0l, &c->ref_l, c->integral_l, cmd_l, &c->volts_l);
    drive_begin(c, w0r, &c->ref_r, c->integral_r, cmd_r, &c->volts_r);
    const skid_vec vel = c->get_velocity(c->body);
    const skid_vec rot = c->get_rotation(c->body);
    const double vwx = vel.x, vwy = vel.y;
    double co = rot.x, si = rot.y;
    const double w = c->get_angular_velocity(c->body);
    /* Body-frame velocity of the centre of mass. */
    const double vx = co * vwx + si * vwy;
    const double vy = co * vwy - si * vwx;
    /* The step is taken in the frame the body has at its end (turned by r dt). */
    const double ct = cos(w * dt), st = sin(w * dt);
    const double qx = ct * vx + st * vy, qy = ct * vy - st * vx;
    double px = vx, py = vy, pw = w, wl = w0l, wr = w0r;
    double lx = qx, ly = qy;
    double mode_l = c->mode_l, mode_r = c->mode_r, used_l = mode_l, used_r = mode_r;
    double fx = 0.0, fy = 0.0, tq = 0.0;
    for (int it = 0; it < c->relinearisations + 1; it++) {
        skid_sums s = sums_at(c, general, px, py, pw, radius * wl, radius * wr);
        double hl, rl, hr, rr;
        belt_row(c, w0l, wl, c->volts_l, mode_l, s.belt_l, s.cond_l, &hl, &rl);
        belt_row(c, w0r, wr, c->volts_r, mode_r, s.belt_r, s.cond_r, &hr, &rr);
        const double cond_l = s.cond_l, cond_r = s.cond_r;
        couple(c, &s, hl, rl, hr, rr, w0l - wl, w0r - wr);
        implicit_wrench(c, &s, qx - px, qy - py, w - pw, &fx, &fy, &tq);
        const double ex = qx + dt * fx / c->mass, ey = qy + dt * fy / c->mass;
        const double ew = w + dt * tq / c->inertia;
        const double dx = ex - px, dw = ew - pw;
        const double wl_lin = wl, wr_lin = wr;
        wl = belt_speed(c, w0l, hl, rl, cond_l, c->lever_l, dx, dw);
        wr = belt_speed(c, w0r, hr, rr, cond_r, c->lever_r, dx, dw);
        used_l = mode_l;
        used_r = mode_r;
        mode_l = voltage_mode(c, w0l, wl, c->volts_l, mode_l);
        mode_r = voltage_mode(c, w0r, wr, c->volts_r, mode_r);
        /* friction.relinearisation_gap, plus the belts' change */
        const double gap = (fabs(ex - lx) + fabs(ey - ly) + c->gap_lever * fabs(ew - pw))
                           + radius * (fabs(wl - wl_lin) + fabs(wr - wr_lin));
        px = ex;
        py = ey;
        pw = ew;
        lx = ex;
        ly = ey;
        if (gap < c->settled && mode_l == used_l && mode_r == used_r) {
            break;
        }
    }
    const double co2 = co * ct - si * st, si2 = si * ct + co * st;
    co = co2;
    si = si2;
    const skid_vec force = {co * fx - si * fy, si * fx + co * fy};
    c->set_force(c->body, force);
    c->set_torque(c->body, tq);
    c->space_step(c->space, dt);
    c->w0_l = w0l;
    c->w0_r = w0r;
    c->wl = wl;
    c->wr = wr;
    c->mode_l = mode_l;
    c->mode_r = mode_r;
    c->used_l = used_l;
    c->used_r = used_r;
    c->general = general;
    c->fx = fx;
    c->fy = fy;
    c->tq = tq;
    c->start_integral_l = c->integral_l;
    c->start_integral_r = c->integral_r;
    end_drives(c);
}

void skid_retake(skid_ctx *c)
{
    /* A wall or a rock stopped part of what the friction step moved: the belts take
     * their step again against the body's actual velocity (held there), and the drives
     * end from there instead (skid_step ended them as if nothing had touched). */
    const double radius = c->radius;
    const double w0l = c->w0_l, w0r = c->w0_r;
    c->integral_l = c->start_integral_l;
    c->integral_r = c->start_integral_r;
    const skid_vec vel = c->get_velocity(c->body);
    const skid_vec rot = c->get_rotation(c->body);
    const double vwx = vel.x, vwy = vel.y, co = rot.x, si = rot.y;
    const double w = c->get_angular_velocity(c->body);
    const skid_sums s = sums_at(c, c->general, co * vwx + si * vwy, co * vwy - si * vwx, w,
                                radius * w0l, radius * w0r);
    const double used_l = c->mode_l, used_r = c->mode_r;
    double hl, rl, hr, rr;
    belt_row(c, w0l, w0l, c->volts_l, used_l, s.belt_l, s.cond_l, &hl, &rl);
    belt_row(c, w0r, w0r, c->volts_r, used_r, s.belt_r, s.cond_r, &hr, &rr);
    c->wl = belt_speed(c, w0l, hl, rl, s.cond_l, c->lever_l, 0.0, 0.0);
    c->wr = belt_speed(c, w0r, hr, rr, s.cond_r, c->lever_r, 0.0, 0.0);
    c->mode_l = voltage_mode(c, w0l, c->wl, c->volts_l, used_l);
    c->mode_r = voltage_mode(c, w0r, c->wr, c->volts_r, used_r);
    c->used_l = used_l;
    c->used_r = used_r;
    end_drives(c);
}

void skid_state(skid_ctx *c)
{
    /* PhysicsBackend.state's numbers: the pose, and the twist of the geometric centre
     * (the CoM's velocity minus r x the CoM offset, body frame). */
    const skid_vec pos = c->get_position(c->body);
    const skid_vec vel = c->get_velocity(c->body);
    const skid_vec rot = c->get_rotation(c->body);
    const double vwx = vel.x, vwy = vel.y, co = rot.x, si = rot.y;
    const double w = c->get_angular_velocity(c->body);
    c->state[0] = pos.x;
    c->state[1] = pos.y;
    c->state[2] = c->get_angle(c->body);
    c->state[3] = co * vwx + si * vwy + w * c->cg_y;
    c->state[4] = co * vwy - si * vwx - w * c->cg_x;
    c->state[5] = w;
    c->state[6] = c->speed_l;
    c->state[7] = c->speed_r;
}
