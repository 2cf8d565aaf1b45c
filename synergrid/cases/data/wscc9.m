% wscc9 -- WSCC three-machine, nine-bus system with an induction machine at bus 8
% (synergrid built-in case)
%
% The "Three Machine Nine Bus Test System" of chapter 3 of the dissertation
% (T. Ademoye, WVU): the Anderson & Fouad 9-bus network, three two-axis transient
% machines with simple static exciters, PSS rows, governors, and a small
% induction machine taking part of the bus-8 load.
%
% Source of every number below: the dissertation's appendix B, "Three Machine Nine
% Bus System (with Induction Motor) Data" (seed text lines 3819-4015), restated in
% docs/theory.md §9.4 (9-bus WSCC).  Transcribed unchanged, including two
% values that differ from Anderson & Fouad's published data (see docs/cases.md):
% - line 1-4 has x = 0.0567 here; Anderson & Fouad (and PST's data3m9b.m) give
%   0.0576.  It shifts the load-flow angles by up to 0.04 degrees.
% - bus 3's reactive generation guess is -0.0109 here (Anderson & Fouad -0.109);
%   a guess only, the load flow computes it.
% One piece of text-extraction damage is repaired: the ind_con row continuation
% was printed as a single ellipsis character; it is MATLAB's "..." here.
%
% No sw_con: the disturbance (three-phase fault on line 6-9 at 0.5 s, cleared
% after 20 ms, line reconnected at 0.54 s; docs/theory.md §9.1) needs a reclosure.

% System base (appendix B).
basmva = 100;

% Bus data (appendix B): bus 1 swing at 1.04 pu (P 0.716, Q 0.27 as printed),
% buses 2 and 3 PV at 1.025 pu (P 1.63 and 0.85), loads at buses 5, 6 and 8.
% number V angle Pg Qg Pl Ql G B type Qmax Qmin kV Vmax Vmin
bus = [ ...
1  1.04   0  0.716  0.27     0.0   0.0   0.0  0.0  1  20  -20  138  1.1  0.9;
2  1.025  0  1.63   0.067    0.0   0.0   0.0  0.0  2  20  -20  138  1.1  0.9;
3  1.025  0  0.85   -0.0109  0.0   0.0   0.0  0.0  2  20  -20  138  1.1  0.9;
4  1.0    0  0.0    0.0      0.0   0.0   0.0  0.0  3  20  -20  138  1.1  0.9;
5  1.0    0  0.0    0.0      1.25  0.5   0.0  0.0  3  20  -20  138  1.1  0.9;
6  1.0    0  0.0    0.0      0.9   0.3   0.0  0.0  3  20  -20  138  1.1  0.9;
7  1.0    0  0.0    0.0      0.0   0.0   0.0  0.0  3  20  -20  138  1.1  0.9;
8  1.0    0  0.0    0.0      1.0   0.35  0.0  0.0  3  20  -20  138  1.1  0.9;
9  1.0    0  0.0    0.0      0.0   0.0   0.0  0.0  3  20  -20  138  1.1  0.9];

% Lines (appendix B).  The line charging is written as in the seed, half the
% total susceptance times two.  A tap of 0 means nominal (1.0) in PST.
% from to r x b tap phase tapmax tapmin tapstep
line = [ ...
1  4  0.0     0.0567  0.0       0.0  0.0  0.0  0.0  0.00;
2  7  0.0     0.0625  0.0       0.0  0.0  0.0  0.0  0.00;
3  9  0.0     0.0586  0.0       0.0  0.0  0.0  0.0  0.00;
4  5  0.01    0.085   0.088*2   0.0  0.0  0.0  0.0  0.00;
4  6  0.017   0.092   0.079*2   0.0  0.0  0.0  0.0  0.00;
5  7  0.032   0.161   0.153*2   0.0  0.0  0.0  0.0  0.00;
6  9  0.039   0.170   0.179*2   0.0  0.0  0.0  0.0  0.00;
7  8  0.0085  0.072   0.0745*2  0.0  0.0  0.0  0.0  0.00;
8  9  0.0119  0.1008  0.1045*2  0.0  0.0  0.0  0.0  0.00];

% Machines (appendix B, "transient model"): 19 PST columns, 100 MVA base,
% x_l = r_a = 0, d_o = 1; x''_d = 0 makes each a two-axis transient machine.
% no bus mva xl ra xd x'd x''d T'do T''do xq x'q x''q T'qo T''qo H d0 d1 bus
mac_con = [ ...
1  1  100  0.00  0.0  0.146   0.0608  0  8.96  0  0.0969  0.0969  0  0.31   0  23.64  1  0  1;
2  2  100  0.00  0.0  0.8958  0.1198  0  6.00  0  0.8645  0.1969  0  0.535  0  6.40   1  0  2;
3  3  100  0.00  0.0  1.3125  0.1813  0  5.89  0  1.2578  0.2500  0  0.600  0  3.01   1  0  3];

% Simple static exciters, type 0, on all three machines (appendix B).
% type mach TR KA TA TB TC VRmax VRmin KE TE E1 SE1 E2 SE2 KF TF
exc_con = [ ...
0  1  0  200.  0.015  0  0  15.0  -15  0  0  0  0  0  0  0  0;
0  2  0  200.  0.015  0  0  15.0  -15  0  0  0  0  0  0  0  0;
0  3  0  200.  0.015  0  0  15.0  -15  0  0  0  0  0  0  0  0];

% PSS of the comparison study (appendix B), washout 5 s, output within +-0.2 pu.
% type mach K Tw T1 T2 T3 T4 Vmax Vmin
pss_con = [ ...
1  1  12.0963  5  0.1882  0.05  0.1882  0.05  0.2  -0.2;
1  2  8.255    5  0.201   0.05  0.137   0.05  0.2  -0.2;
1  3  0.082    5  0.631   0.05  0.629   0.05  0.2  -0.2];

% Thermal turbine-governors (appendix B): as the smib's but T_max = 2.0 pu.
% type mach wf 1/R Tmax Ts Tc T3 T4 T5
tg_con = [ ...
1  1  1  25.0  2.0  0.1  0.5  0.0  1.25  5.0;
1  2  1  25.0  2.0  0.1  0.5  0.0  1.25  5.0;
1  3  1  25.0  2.0  0.1  0.5  0.0  1.25  5.0];

% Induction machine at bus 8 (appendix B): a 660 V, 250 kW single-cage machine
% whose ohmic data are turned into per unit on its own 0.25 MVA base by dividing
% by base_Z = 660^2 / 250e3 = 1.7424 ohm.  H = 8.22 s; it takes the fraction
% 0.006 of the bus-8 load (column 15).  The appendix calls it an induction
% generator, the chapter-3 text an inductive load.
rated_voltage = 660;   % V
rated_power   = 250;   % kW
base_Z = rated_voltage^2 / (rated_power*1000);

% no bus mva rs xs Xm rr xr H (10-14 unused) frac
ind_con = [ ...
1  8  0.25  .00708/base_Z  .0762/base_Z  3.44979/base_Z  .00759/base_Z ...
.23289/base_Z  8.22*1  0  0  0  0  0  .006];

% Load torque of the induction machine (appendix B):
% T = f1 * slip^i1 + f2 * (1 - slip)^i2 with f1 = 2, i1 = 1, f2 = 2, i2 = 1.5.
% no bus f1 i1 f2 i2
mld_con = [1 8 2 1 2 1.5];
