## The Octave peer (bench/peers/README.md): the full formulation and the
## seed paper's baseline written from docs/ARCHITECTURE.md and the solver headers'
## documented model, solved with lsqnonlin from octave-optim (the open
## counterpart of the original system's solver; finite-difference Jacobians,
## given by complex steps). Reads a problem written by `peers_pointcal
## solve`, writes its solutions and solve times (CPU time, median of N) as JSON.
##
##   octave-cli -q peer_octave.m PROBLEM.json RESULT.json [--repeat N]
##
## Units mm and rad; T_a_b maps b to a. Vectorised over records: batched
## 3x3 matrices are R x 3 x 3 arrays.
1;

function C = bmul (A, B)  # batched A * B; either may be a plain 3x3
  if (ndims (A) == 2 && rows (A) == 3), A = reshape (A, [1 3 3]); endif
  if (ndims (B) == 2 && rows (B) == 3), B = reshape (B, [1 3 3]); endif
  C = zeros (max (size (A, 1), size (B, 1)), 3, 3);
  for i = 1:3
    for j = 1:3
      C(:, i, j) = A(:, i, 1) .* B(:, 1, j) + A(:, i, 2) .* B(:, 2, j) + A(:, i, 3) .* B(:, 3, j);
    endfor
  endfor
endfunction

function y = bmv (A, v)  # batched A * v, v R x 3 (or 1 x 3)
  y = [A(:,1,1).*v(:,1) + A(:,1,2).*v(:,2) + A(:,1,3).*v(:,3), ...
       A(:,2,1).*v(:,1) + A(:,2,2).*v(:,2) + A(:,2,3).*v(:,3), ...
       A(:,3,1).*v(:,1) + A(:,3,2).*v(:,2) + A(:,3,3).*v(:,3)];
endfunction

function R = rodrigues (w)  # one rotation vector (3) -> 3x3; analytic in w (complex steps pass)
  w = w(:);
  theta2 = sum (w .^ 2);
  K = [0 -w(3) w(2); w(3) 0 -w(1); -w(2) w(1) 0];
  if (abs (theta2) < 1e-16)
    R = eye (3) + (1 - theta2 / 6) * K + (0.5 - theta2 / 24) * K * K;
  else
    theta = sqrt (theta2);
    R = eye (3) + sin (theta) / theta * K + (1 - cos (theta)) / theta2 * K * K;
  endif
endfunction

function [r, J] = with_jacobian (f, x)
  ## The residual and its Jacobian by complex steps: exact to rounding, one
  ## complex evaluation per column (finite differences lose ~1e-8 relative,
  ## which the flat delta_6 / laser-mount direction amplifies past 1e-8 rad).
  ## Transposes in this file are .' so that nothing conjugates.
  r = f (x);
  if (nargout > 1)
    h = 1e-30;
    J = zeros (numel (r), numel (x));
    for j = 1:numel (x)
      xc = complex (x);
      xc(j) += 1i * h;
      J(:, j) = imag (f (xc)) / h;
    endfor
  endif
endfunction

function [e1, e2, d] = mount_basis (d)  # e1 from the flange axis least aligned with d
  d = d(:) / norm (d);
  [~, axis] = min (abs (d));
  e1 = zeros (3, 1); e1(axis) = 1;
  e1 = e1 - (e1' * d) * d; e1 = e1 / norm (e1);
  e2 = cross (d, e1);
endfunction

function ok = tolerance_ok (t)
  ok = isstruct (t) && t.position_mm > 0 && t.angle_rad > 0;
endfunction

function c = cell_of (p)
  c.mdh = strcmp (p.robot.convention, "mdh");
  J = p.robot.joints;
  c.n = numel (J);
  c.d = [J.d]; c.a = [J.a]; c.alpha = [J.alpha]; c.theta_offset = [J.theta_offset];
  c.T_base_link0 = p.robot.T_base_link0; c.T_linkN_flange = p.robot.T_linkN_flange;
  c.laser_origin = p.laser.origin(:)';
  [e1, e2, d] = mount_basis (p.laser.direction);
  c.e1 = e1'; c.e2 = e2'; c.laser_dir = d';
  c.laser_tol = p.laser.tolerance;
  P = p.psds;
  c.P = numel (P);
  c.psd_ids = {P.id};
  c.T_fixture_psd = cell (1, c.P);
  c.psd_tol = cell (1, c.P);
  for k = 1:c.P
    c.T_fixture_psd{k} = P(k).T_fixture_psd;
    c.psd_tol{k} = P(k).tolerance;
  endfor
  targets = p.targets;
  c.target_ids = {targets.id};
  c.noise = p.noise; c.options = p.options;
  S = p.starts;
  if (ndims (S) == 2), S = reshape (S, [1 4 4]); endif
  c.starts = cell (1, size (S, 1));
  for k = 1:size (S, 1), c.starts{k} = squeeze (S(k, :, :)); endfor
  ## Records: each chain up to its last lit PSD; none lit: skipped.
  recs = p.records;
  if (! iscell (recs)), recs = num2cell (recs); endif
  q = []; target_of = []; chains = {}; lits = {}; reads = {}; counts_of = {};
  for r = 1:numel (recs)
    rec = recs{r};
    t = find (strcmp (c.target_ids, rec.target));
    chain_ids = targets(t).chain;
    if (! iscell (chain_ids)), chain_ids = {chain_ids}; endif
    ps = rec.psd; if (! iscell (ps)), ps = num2cell (ps); endif
    read_ids = cellfun (@(s) s.id, ps, "UniformOutput", false);
    lit = false (1, numel (chain_ids)); xy = zeros (numel (chain_ids), 2); chain = zeros (1, numel (chain_ids));
    n_reads = ones (1, numel (chain_ids));
    for k = 1:numel (chain_ids)
      chain(k) = find (strcmp (c.psd_ids, chain_ids{k}));
      m = find (strcmp (read_ids, chain_ids{k}));
      if (! isempty (m))
        lit(k) = true; xy(k, :) = [ps{m}.x, ps{m}.y];
        ## Device reads averaged into the reading: variance psd_mm^2 / reads (CONTRACT.md section 5).
        if (isfield (ps{m}, "reads")), n_reads(k) = ps{m}.reads; endif
        if (! (n_reads(k) >= 1 && n_reads(k) == fix (n_reads(k))))
          error ("record %d: reads of %s must be an integer >= 1", rec.id, chain_ids{k});
        endif
      endif
    endfor
    last = find (lit, 1, "last");
    if (isempty (last)), continue; endif
    q(end+1, :) = rec.joints(:)';
    target_of(end+1) = t;
    chains{end+1} = chain(1:last); lits{end+1} = lit(1:last); reads{end+1} = xy(1:last, :);
    counts_of{end+1} = n_reads(1:last);
  endfor
  c.R = rows (q); c.q = q; c.target_of = target_of;
  c.K = max (cellfun (@numel, chains));
  c.chain = zeros (c.R, c.K); c.lit = false (c.R, c.K); c.reading = zeros (c.R, c.K, 2);
  c.reads = ones (c.R, 2 * c.K);  # per raw residual column (x, y of each chain PSD)
  for i = 1:c.R
    L = numel (chains{i});
    c.chain(i, 1:L) = chains{i}; c.lit(i, 1:L) = lits{i}; c.reading(i, 1:L, :) = reshape (reads{i}, [1 L 2]);
    c.reads(i, 1:2*L) = reshape ([counts_of{i}; counts_of{i}], 1, []);
  endfor
  ## Whitening groups: records with the same count of lit readings; columns
  ## index the record's row of the R x 2K raw residual, chain order, x then y.
  counts = sum (c.lit, 2);
  c.group_sizes = unique (counts)';
  c.group_rows = {}; c.group_cols = {};
  for L = c.group_sizes
    rows_g = find (counts == L);
    cols = zeros (numel (rows_g), 2 * L);
    for g = 1:numel (rows_g)
      ks = find (c.lit(rows_g(g), :));
      cols(g, :) = reshape ([2 * ks - 1; 2 * ks], 1, []);
    endfor
    c.group_rows{end+1} = rows_g; c.group_cols{end+1} = cols;
  endfor
  used = unique (c.chain(c.chain > 0))';
  c.free_psd = [];
  if (c.options.free_psd_geometry)
    for k = used
      if (tolerance_ok (c.psd_tol{k})), c.free_psd(end+1) = k; endif
    endfor
  endif
  c.free_laser = c.options.free_laser_mount && tolerance_ok (c.laser_tol);
  fixed = c.options.fixed_joints(:)' + 1;
  c.free_joints = setdiff (1:c.n, fixed);
endfunction

function [R, p] = flange (c, theta)  # T_base_flange at theta = q + delta, R x 3 x 3 and R x 3
  N = rows (theta);
  th = theta + c.theta_offset;
  R = repmat (reshape (c.T_base_link0(1:3, 1:3), [1 3 3]), [N 1 1]);
  p = repmat (c.T_base_link0(1:3, 4)', [N 1]);
  for i = 1:c.n
    ct = cos (th(:, i)); st = sin (th(:, i));
    ca = cos (c.alpha(i)); sa = sin (c.alpha(i)); a = c.a(i); d = c.d(i);
    L = zeros (N, 3, 3);
    if (! c.mdh)  # Rz(theta) Tz(d) Tx(a) Rx(alpha)
      L(:,1,1) = ct; L(:,1,2) = -st * ca; L(:,1,3) = st * sa;
      L(:,2,1) = st; L(:,2,2) = ct * ca;  L(:,2,3) = -ct * sa;
      L(:,3,2) = sa; L(:,3,3) = ca;
      t = [a * ct, a * st, d * ones(N, 1)];
    else  # Rx(alpha) Tx(a) Rz(theta) Tz(d)
      L(:,1,1) = ct; L(:,1,2) = -st;
      L(:,2,1) = st * ca; L(:,2,2) = ct * ca; L(:,2,3) = -sa;
      L(:,3,1) = st * sa; L(:,3,2) = ct * sa; L(:,3,3) = ca;
      t = repmat ([a, -sa * d, ca * d], [N 1]);
    endif
    p = p + bmv (R, t);
    R = bmul (R, L);
  endfor
  p = p + bmv (R, repmat (c.T_linkN_flange(1:3, 4)', [N 1]));
  R = bmul (R, c.T_linkN_flange(1:3, 1:3));
endfunction

function [delta, Rf, tf, psd_dev, laser_dev] = unpack (c, x, R_ref, fixture_only)
  delta = zeros (1, c.n); psd_dev = zeros (c.P, 4); laser_dev = zeros (1, 4);
  k = 0;
  if (! fixture_only)
    delta(c.free_joints) = x(1:numel (c.free_joints));
    k = numel (c.free_joints);
  endif
  Rf = rodrigues (x(k+1:k+3)) * R_ref;
  tf = x(k+4:k+6)(:).';
  k += 6;
  if (! fixture_only)
    for p = c.free_psd
      psd_dev(p, :) = x(k+1:k+4); k += 4;
    endfor
    if (c.free_laser), laser_dev = x(k+1:k+4)(:).'; endif
  endif
endfunction

function out = crossings (c, theta, Rf, tf, psd_dev, laser_dev)  # predicted minus read, R x 2K
  [Rb, pb] = flange (c, theta);
  N = rows (theta);
  o_f = c.laser_origin + laser_dev(1) * c.e1 + laser_dev(2) * c.e2;
  u_f = (rodrigues (laser_dev(3) * c.e1 + laser_dev(4) * c.e2) * c.laser_dir.').';
  origin = pb + bmv (Rb, repmat (o_f, [N 1]));
  u = bmv (Rb, repmat (u_f, [N 1]));
  ## PSD frames in the base: T_base_fixture * T_fixture_psd * Trans(x, y, 0) * Rot([tx, ty, 0]).
  R_bp = zeros (c.P, 3, 3); t_bp = zeros (c.P, 3);
  for k = 1:c.P
    T = c.T_fixture_psd{k};
    R_fp = T(1:3, 1:3) * rodrigues ([psd_dev(k, 3), psd_dev(k, 4), 0]);
    t_fp = T(1:3, 4) + T(1:3, 1:3) * [psd_dev(k, 1); psd_dev(k, 2); 0];
    R_bp(k, :, :) = Rf * R_fp;
    t_bp(k, :) = (Rf * t_fp).' + tf;
  endfor
  out = zeros (N, 2 * c.K);
  for k = 1:c.K
    m = c.chain(:, k) > 0;
    idx = c.chain(m, k);
    Rk = R_bp(idx, :, :); ok = t_bp(idx, :);
    n = Rk(:, :, 3);
    o = origin(m, :); v = u(m, :);
    t = sum (n .* (ok - o), 2) ./ sum (n .* v, 2);
    hit = o + t .* v;
    rel = hit - ok;
    x = sum (Rk(:, :, 1) .* rel, 2); y = sum (Rk(:, :, 2) .* rel, 2);
    out(m, 2*k-1) = x - c.reading(m, k, 1);
    out(m, 2*k) = y - c.reading(m, k, 2);
    origin(m, :) = hit;
    u(m, :) = v - 2 * sum (v .* n, 2) .* n;
  endfor
endfunction

function W = weights (c, delta, Rf, tf, psd_dev, laser_dev)
  ## W per record with W' W = (s_psd^2 / N + s_q^2 J_q J_q')^-1 (N: diagonal of each
  ## reading's reads), J_q by central differences.
  theta = c.q + delta;
  s_psd2 = c.noise.psd_mm^2; s_q2 = c.noise.joint_rad^2;
  h = 1e-6;
  J = zeros (c.R, 2 * c.K, c.n);
  if (s_q2 > 0)
    for j = 1:c.n
      e = zeros (1, c.n); e(j) = h;
      J(:, :, j) = (crossings (c, theta + e, Rf, tf, psd_dev, laser_dev) ...
                    - crossings (c, theta - e, Rf, tf, psd_dev, laser_dev)) / (2 * h);
    endfor
  endif
  W = cell (1, numel (c.group_sizes));
  for g = 1:numel (c.group_sizes)
    rows_g = c.group_rows{g}; cols = c.group_cols{g}; L = 2 * c.group_sizes(g);
    Wg = zeros (numel (rows_g), L, L);
    for i = 1:numel (rows_g)
      Jr = squeeze (J(rows_g(i), cols(i, :), :));
      if (L == 1), Jr = Jr(:)'; endif
      C = diag (s_psd2 ./ c.reads(rows_g(i), cols(i, :))) + s_q2 * (Jr * Jr');
      Wg(i, :, :) = inv (chol (C, "lower"));  # W = L^-1: W' W = C^-1
    endfor
    W{g} = Wg;
  endfor
endfunction

function r = whitened (c, W, x, R_ref, fixture_only)
  [delta, Rf, tf, psd_dev, laser_dev] = unpack (c, x, R_ref, fixture_only);
  raw = crossings (c, c.q + delta, Rf, tf, psd_dev, laser_dev);
  r = [];
  for g = 1:numel (c.group_sizes)
    rows_g = c.group_rows{g}; cols = c.group_cols{g}; L = 2 * c.group_sizes(g);
    e = raw(sub2ind (size (raw), repmat (rows_g, [1 L]), cols));  # G x L
    Wg = W{g};
    wr = zeros (size (e));
    for a = 1:L
      for b = 1:L
        wr(:, a) += Wg(:, a, b) .* e(:, b);
      endfor
    endfor
    r = [r; reshape(wr.', [], 1)];
  endfor
  if (! fixture_only)
    for p = c.free_psd
      t = c.psd_tol{p};
      r = [r; (psd_dev(p, :) ./ [t.position_mm, t.position_mm, t.angle_rad, t.angle_rad]).'];
    endfor
    if (c.free_laser)
      t = c.laser_tol;
      r = [r; (laser_dev ./ [t.position_mm, t.position_mm, t.angle_rad, t.angle_rad]).'];
    endif
  endif
endfunction

function n = iterations_of (out)  # lsqnonlin's output names them differently across versions
  n = 0;
  for f = {"iterations", "niter"}
    if (isfield (out, f{1})), n = out.(f{1}); return; endif
  endfor
endfunction

function o = lsq_options ()
  o = optimset ("TolFun", 1e-15, "MaxIter", 1000, "Display", "off", "Jacobian", "on");
endfunction

function s = solve_full (c)
  ## Stage 1: the fixture pose alone from each start, offsets and deviations
  ## at zero, weights at the start; stage 2: everything, the weights
  ## recomputed at the estimate before each of weight_updates solves.
  best_cost = Inf; evaluations = 0;
  for k = 1:numel (c.starts)
    S = c.starts{k}; R_ref = S(1:3, 1:3); t0 = S(1:3, 4)';
    W = weights (c, zeros (1, c.n), R_ref, t0, zeros (c.P, 4), zeros (1, 4));
    [x, resnorm, ~, ~, out] = lsqnonlin (@(v) with_jacobian (@(u) whitened (c, W, u, R_ref, true), v), [0; 0; 0; t0(:)], [], [], lsq_options ());
    evaluations += iterations_of (out);
    if (resnorm < best_cost)
      best_cost = resnorm; best_R = rodrigues (x(1:3)) * R_ref; best_t = x(4:6);
    endif
  endfor
  R_ref = best_R;
  nj = numel (c.free_joints);
  x = [zeros(nj, 1); zeros(3, 1); best_t(:); zeros(4 * numel (c.free_psd) + 4 * c.free_laser, 1)];
  for pass = 1:c.options.weight_updates
    [delta, Rf, tf, psd_dev, laser_dev] = unpack (c, x, R_ref, false);
    W = weights (c, delta, Rf, tf, psd_dev, laser_dev);
    [x, resnorm, ~, exitflag, out] = lsqnonlin (@(v) with_jacobian (@(u) whitened (c, W, u, R_ref, false), v), x, [], [], lsq_options ());
    evaluations += iterations_of (out);
    [delta, Rf, tf, psd_dev, laser_dev] = unpack (c, x, R_ref, false);
    x(nj+1:nj+3) = 0;  # re-centre the rotation: the next pass starts at a zero increment
    R_ref = Rf;
  endfor
  s.converged = exitflag > 0;
  s.offsets = delta;
  s.T_base_fixture = [Rf, tf(:); 0 0 0 1];
  s.psd_deviation = cell (1, c.P);
  for p = 1:c.P
    if (any (c.free_psd == p)), s.psd_deviation{p} = psd_dev(p, :); else, s.psd_deviation{p} = []; endif
  endfor
  if (c.free_laser), s.laser_deviation = laser_dev; else, s.laser_deviation = []; endif
  s.cost = 0.5 * resnorm;
  s.iterations = evaluations;
endfunction

function [o, u] = lines (c, delta)  # nominal beam lines at q + delta, R x 3
  [R, p] = flange (c, c.q + delta);
  o = p + bmv (R, repmat (c.laser_origin, [c.R 1]));
  u = bmv (R, repmat (c.laser_dir, [c.R 1]));
endfunction

function r = midpoint_spread (c, delta, I, J, G, group)
  [o, u] = lines (c, delta(:).');
  o1 = o(I, :); u1 = u(I, :); o2 = o(J, :); u2 = u(J, :);
  w = o1 - o2;
  b = sum (u1 .* u2, 2); d = sum (u1 .* w, 2); e = sum (u2 .* w, 2);
  den = 1 - b .* b;
  s = (b .* e - d) ./ den; t = (e - b .* d) ./ den;
  mid = 0.5 * ((o1 + s .* u1) + (o2 + t .* u2));
  mean_g = G * mid;
  r = reshape ((mid - mean_g(group, :)).', [], 1);
endfunction

function s = solve_paper (c)
  ## Midpoints of the common perpendiculars of record pairs of different
  ## targets aimed at the same first PSD, minus each group's mean; nominal
  ## laser; bounded least squares on all offsets from zero.
  opts = c.options.paper;
  [o0, u0] = lines (c, zeros (1, c.n));
  first = c.chain(:, 1);
  I = []; J = [];
  for i = 1:c.R
    for j = i+1:c.R
      if (c.target_of(i) == c.target_of(j) || first(i) != first(j)), continue; endif
      if (norm (cross (u0(i, :), u0(j, :))) < sin (opts.parallel_tolerance_rad)), continue; endif
      I(end+1) = i; J(end+1) = j;
    endfor
  endfor
  if (numel (I) > opts.max_pairs)
    stride = numel (I) / opts.max_pairs;
    keep = floor ((0:opts.max_pairs-1) * stride) + 1;
    I = I(keep); J = J(keep);
  endif
  group_ids = [];
  for i = I
    if (! any (group_ids == first(i))), group_ids(end+1) = first(i); endif
  endfor
  group = arrayfun (@(i) find (group_ids == first(i)), I)';
  G = zeros (numel (group_ids), numel (I));
  G(sub2ind (size (G), group', 1:numel (I))) = 1;
  G = G ./ sum (G, 2);
  b = opts.bound_rad;
  [x, resnorm, ~, exitflag, out] = lsqnonlin (@(v) with_jacobian (@(u) midpoint_spread (c, u, I, J, G, group), v), zeros (c.n, 1), ...
                                              -b * ones (c.n, 1), b * ones (c.n, 1), lsq_options ());
  s.converged = exitflag > 0;
  s.offsets = x(:)';
  s.cost = 0.5 * resnorm;
  s.iterations = iterations_of (out);
endfunction

function t = timed (repeat, f)
  times = zeros (1, repeat);
  for k = 1:repeat
    start = cputime ();
    sol = f ();
    times(k) = cputime () - start;
  endfor
  t.solution = sol; t.time_s = median (times); t.times_s = times;
endfunction

args = argv ();
if (! (numel (args) == 2 || (numel (args) == 4 && strcmp (args{3}, "--repeat"))))
  error ("usage: peer_octave.m PROBLEM.json RESULT.json [--repeat N]");
endif
repeat = 3;
if (numel (args) == 4), repeat = str2double (args{4}); endif
warning ("off", "Octave:shadowed-function");
pkg load optim
start = cputime ();
problem = jsondecode (fileread (args{1}));
c = cell_of (problem);
result.tool = "octave";
result.version = sprintf ("%s, optim %s", version (), pkg ("list", "optim"){1}.version);
result.records = c.R;
result.parse_s = cputime () - start;
result.full = timed (repeat, @() solve_full (c));
result.paper = timed (repeat, @() solve_paper (c));
f = fopen (args{2}, "w");
fputs (f, jsonencode (result));
fclose (f);
