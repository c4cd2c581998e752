/* The C step's state (``_kernel_step.c``); read by cffi as well, so plain declarations only. */

typedef struct {
    double x, y;
} skid_vec; /* chipmunk's cpVect */

typedef struct {
    /* chipmunk's own accessors, as pymunk's compiled module exports them */
    void *body;
    void *space;
    skid_vec (*get_position)(void *body);
    skid_vec (*get_velocity)(void *body);
    skid_vec (*get_rotation)(void *body);
    double (*get_angle)(void *body);
    double (*get_angular_velocity)(void *body);
    void (*set_force)(void *body, skid_vec force);
    void (*set_torque)(void *body, double torque);
    void (*space_step)(void *space, double dt);

    /* the step: rate, body, slip scale, friction.RELINEARISATIONS, SETTLED_MPS and
     * GAP_LEVER_M */
    double dt, mass, inertia, eps2, wheel_max;
    int relinearisations;
    double settled, gap_lever;

    /* motors.MotorConstants (inertia J is wheel_inertia) and motors.track_levers */
    double gain, emf, volts, kp, ki, wheel_inertia, lag, radius;
    double lever_l, lever_r;

    /* friction.flat_tracks: per track its side, line b, summed N f_r, sample count and
     * samples (a_k, N_k mu_long, N_k mu_lat, N_k mu_lat a_k, N_k mu_lat a_k^2) */
    int n_tracks;
    int track_side[2];
    double track_b[2];
    double track_roll[2];
    int track_count[2];
    double *track_samples[2];

    /* contacts.Layout and the coefficients per sample, for skid_contacts */
    int n_samples;
    double *sample_x;
    double *sample_y;
    int *sample_side;
    double *sample_load;
    double side_load[2];
    double cg_x, cg_y;
    double *mu_long;
    double *mu_lat;
    double *roll;
    double robot_mu_long, robot_mu_lat, robot_roll;

    /* the level's bumps (level.Bump, in the level's order) and the tracks' geometry */
    int n_bumps;
    double *bump_x;
    double *bump_y;
    double *bump_radius;
    double *bump_height;
    double *bump_grip;
    double half_length, half_gauge;
    int *bumps_over; /* the indices of the bumps under the robot's box, for skid_pose */
    int *bumps_near; /* room for those of them that reach a track */

    /* the contacts of the general sums (friction.ContactTerms, 8 numbers each) */
    int n_terms;
    double *terms;

    /* both drives (motors.TrackDrive) and voltage branches */
    double speed_l, ref_l, integral_l, speed_r, ref_r, integral_r;
    double mode_l, mode_r;

    /* the last step, for skid_retake */
    int general;
    double volts_l, volts_r, w0_l, w0_r, wl, wr, used_l, used_r;
    double start_integral_l, start_integral_r;

    /* the last step's wrench: force (end-of-step body frame) and torque */
    double fx, fy, tq;

    /* skid_state's output: x, y [m], angle [rad], u, v [m/s], r [rad/s], W_l, W_r */
    double state[8];
} skid_ctx;

int skid_pose(skid_ctx *c, int n_over, int terrain);
void skid_step(skid_ctx *c, double cmd_l, double cmd_r, int general);
void skid_retake(skid_ctx *c);
void skid_state(skid_ctx *c);
