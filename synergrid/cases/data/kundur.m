% kundur -- Kundur's two-area, four-machine system (synergrid built-in case)
%
% Two identical areas joined by a double tie (3-101-13); about 400 MW flows from
% area 1 to area 2.  Four 900 MVA two-axis transient machines with simple static
% exciters and governors; PSS rows on generators 2 and 3, the GA-tuned PSS the
% dissertation compares against.  It is the "Two Area System" of chapters 3-5 of
% the dissertation (T. Ademoye, WVU).
%
% Source of every number below: the dissertation's appendix C, "Two Area-Four
% Machine System Data" (seed text lines 4016-4128), restated in docs/theory.md
% §9.4 (two-area Kundur).  Transcribed unchanged except for one repair of
% text-extraction damage: the last line row (12-120) printed its tap limits as
% "0    .   0.", which is not a valid matrix row; it is "0. 0. 0." here, as in
% every other row without a tap changer.
%
% Model notes:
% - appendix C's comment says "sub-transient model", but its rows have
%   x''_d = 0 under the heading "Transient Model": PST reads them as two-axis
%   transient machines (mac_tra), as the dissertation's text says.
% - buses 3 and 13 are PQ buses with fixed reactive injections of 2.00 and
%   3.50 pu (q_gen column); bus 101 has a 1.60 pu capacitive shunt.
% - appendix C's exciters have T_A = 0; Table 5.1 of chapter 5 uses T_A = 0.05 s
%   (docs/theory.md §5.2, M8).  T_A = 0 is kept here.
% No sw_con: every two-area disturbance of the dissertation (docs/theory.md §9.1)
% recloses the faulted line, which PST 3.0 switching cannot express.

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
