% kundur_svc -- Kundur's two-area system with an SVC at bus 101 (synergrid built-in case)
%
% The chapter-4 two-area study of the dissertation (T. Ademoye, WVU), section 4.3
% and Figure 4.9: "a SVC is placed at bus 101", the mid-point of the tie between
% the two areas, with a supplementary damping controller fed by the power of one
% tie line.  Everything but the SVC is the kundur case (appendix C) unchanged.
%
% Sources:
% - bus, line, mac_con, exc_con, tg_con, pss_con: the dissertation's appendix C
%   (seed text lines 4016-4128), as in kundur.m, with the same single repair of
%   text-extraction damage (tap limits of line 12-120 printed "0    .   0.");
% - the SVC: the dissertation gives no SVC data for the two-area system.  As
%   docs/theory.md §9.4 proposes, the SVC of appendix A (shc_con,
%   svcm_ctrl; seed lines 3786-3818) is assumed, moved to bus 101.
%
% The SVC and the 1.60 pu shunt at bus 101.  Appendix C puts a fixed 1.60 pu
% capacitor at bus 101, the bus chapters 4 and 5 call the SVC bus, and the seed
% does not say whether the SVC replaces it.  It cannot: the assumed SVC ranges
% from -0.818 to +1.0 pu, so without the capacitor bus 101 falls to about 0.92 pu
% and the SVC would sit at its capacitive limit.  The capacitor is therefore kept
% and the SVC added beside it: with the capacitor alone bus 101 is at about
% 0.993 pu, so holding V_ref = 1.00 needs a small capacitive SVC susceptance,
% well inside its range.  The pre-fault network is the kundur one.
%
% Model notes: as kundur.m (two-axis transient machines, T_A = 0, fixed reactive
% injections at buses 3 and 13).  No sw_con: the chapter-4 disturbance (fault on
% line 3-101 at 0.1 s, line out at 0.19 s, reclosed at 0.24 s; docs/theory.md
% §9.1) needs a reclosure.

% Bus data (appendix C): bus 1 swing at 1.03 pu; PV buses 2 (1.01 pu, 7.00),
% 11 (1.03 pu, 7.19) and 12 (1.01 pu, 7.00).  Loads 9.67 + j1 (bus 4) and
% 17.67 + j1 (bus 14).
% number V angle Pg Qg Pl Ql G B type Qmax Qmin kV Vmax Vmin
bus = [ ...
1    1.03    0  7.00  1.85  0      0  0  0     1  99.0  -99.0  22.0   1.1   .9;
2    1.01    0  7.00  2.35  0      0  0  0     2  99.0  -99.0  22.0   1.1   .9;
3    0.9781  0  0.00  2.00  0      0  0  0     3  0.0   0.0    500.0  1.5   .5;
4    0.95    0  0.00  0.00  9.67   1  0  0     3  0.0   0.0    115.0  1.05  .95;
10   1.0103  0  0.00  0.00  0      0  0  0     3  0.0   0.0    230.0  1.5   .5;
11   1.03    0  7.19  1.76  0      0  0  0     2  99.0  -99.0  22.0   1.1   .9;
12   1.01    0  7.00  2.02  0      0  0  0     2  99.0  -99.0  22.0   1.1   .9;
13   0.9899  0  0.00  3.50  0      0  0  0     3  0.0   0.0    500.0  1.5   .5;
14   0.95    0  0.00  0.00  17.67  1  0  0     3  0.0   0.0    115.0  1.05  .95;
20   0.9876  0  0.00  0.00  0      0  0  0     3  0.0   0.0    230.0  1.5   .5;
101  1.0     0  0.00  0.00  0      0  0  1.60  3  99.0  -99.0  500.0  1.5   .5;
110  1.0125  0  0.00  0.00  0      0  0  0     3  0.0   0.0    230.0  1.5   .5;
120  0.9938  0  0.00  0.00  0      0  0  0     3  0.0   0.0    230.0  1.5   .5];

% Lines (appendix C): single generator step-up transformers, the load
% transformers 3-4 and 13-14 with tap limits 0.8-1.2 in steps of 0.05, and the
% two tie circuits 3-101 and 101-13.
% from to r x b tap phase tapmax tapmin tapstep
line = [ ...
1    10   0.0     0.0167  0.00    1.0  0.0  0.   0.   0.;
2    20   0.0     0.0167  0.00    1.0  0.0  0.   0.   0.;
10   20   0.0025  0.025   0.0437  1.0  0.0  0.   0.   0.;
20   3    0.001   0.010   0.0175  1.0  0.0  0.   0.   0.;
3    4    0.0     0.005   0.00    1.0  0.0  1.2  0.8  0.05;
3    101  0.011   0.110   0.1925  1.0  0.0  0.   0.   0.;
3    101  0.011   0.110   0.1925  1.0  0.0  0.   0.   0.;
101  13   0.011   0.11    0.1925  1.0  0.0  0.   0.   0.;
101  13   0.011   0.11    0.1925  1.0  0.0  0.   0.   0.;
13   120  0.001   0.01    0.0175  1.0  0.0  0.   0.   0.;
13   14   0.0     0.005   0.00    1.0  0.0  1.2  0.8  0.05;
120  110  0.0025  0.025   0.0437  1.0  0.0  0.   0.   0.;
11   110  0.0     0.0167  0.00    1.0  0.0  0.   0.   0.;
12   120  0.0     0.0167  0.00    1.0  0.0  0.   0.   0.];

% Machines (appendix C): four identical 900 MVA units, 19 PST columns.
% no bus mva xl ra xd x'd x''d T'do T''do xq x'q x''q T'qo T''qo H d0 d1 bus
mac_con = [ ...
1  1   900  0.200  0.0025  1.8  0.30  0.00  8.00  0.00  1.7  0.55  0.00  0.4  0.00  6.5  1  0  1;
2  2   900  0.200  0.0025  1.8  0.30  0.00  8.00  0.00  1.7  0.55  0.00  0.4  0.00  6.5  1  0  2;
3  11  900  0.200  0.0025  1.8  0.30  0.00  8.00  0.00  1.7  0.55  0.00  0.4  0.00  6.5  1  0  11;
4  12  900  0.200  0.0025  1.8  0.30  0.00  8.00  0.00  1.7  0.55  0.00  0.4  0.00  6.5  1  0  12];

% Simple static exciters, type 0 (appendix C): T_R = 0.01 s, K_A = 200, T_A = 0,
% V_R within +-10; 20 columns as printed.
% type mach TR KA TA TB TC VRmax VRmin (11 unused columns)
exc_con = [ ...
0  1  0.01  200  0  0  0  10  -10  0  0  0  0  0  0  0  0  0  0  0;
0  2  0.01  200  0  0  0  10  -10  0  0  0  0  0  0  0  0  0  0  0;
0  3  0.01  200  0  0  0  10  -10  0  0  0  0  0  0  0  0  0  0  0;
0  4  0.01  200  0  0  0  10  -10  0  0  0  0  0  0  0  0  0  0  0];

% Thermal turbine-governors (appendix C): T_max = 1.0 pu on the machine base.
% type mach wf 1/R Tmax Ts Tc T3 T4 T5
tg_con = [ ...
1  1  1  25.0  1.0  0.1  0.5  0.0  1.25  5.0;
1  2  1  25.0  1.0  0.1  0.5  0.0  1.25  5.0;
1  3  1  25.0  1.0  0.1  0.5  0.0  1.25  5.0;
1  4  1  25.0  1.0  0.1  0.5  0.0  1.25  5.0];

% GA-tuned PSS on generators 2 and 3 (appendix C; the same transfer functions
% G2(s), G3(s) as chapter 3): washout 20 s, two identical lead-lag stages,
% output within +0.2/-0.05 pu.
% type mach K Tw T1 T2 T3 T4 Vmax Vmin
pss_con = [ ...
1  2  47.16  20.0  0.7109  0.155    0.7109  0.155    0.2  -0.05;
1  3  300    20.0  0.15    0.08431  0.15    0.08431  0.2  -0.05];

% SVC at bus 101: appendix A's shc_con with the bus number changed from 2 to 101;
% every other entry as in appendix A (V_ref = 1.00 pu, voltage control, SVC,
% no transformer, |X_C| = 1 pu, X_L/X_C = 0.55, in the load flow).  Column 12
% (220 kV) is appendix A's ac base; bus 101 is a 500 kV bus, but the per-unit
% SVC model does not use it.
% bus Vref control model xt Xc Xl/Xc LF alpha_crit Cdc Vdc kV turns
shc_con = [101 1.00 1 0 0 1 0.55 1 0 0 0 220 0];

% The SVC's internal PI regulator (appendix A, unchanged): on, K_p = 20,
% K_i = 0.3, |I_svc| limited to 5 pu.
% no on Kp Ki - - Ilim -
svcm_ctrl = [1 1 20 0.3 0 0 5 0];
