% smib -- single machine, infinite bus (synergrid built-in case)
%
% One 100 MVA steam unit (bus 1) feeds an infinite bus (bus 3) through a step-up
% transformer (1-2) and two parallel lossless lines (2-3).  It is the system of
% chapter 3 of the dissertation (T. Ademoye, WVU), "Single Machine Infinite Bus".
%
% Source of every number below: the dissertation's appendix A, "Single Machine
% Infinite Bus System Data" (seed text lines 3663-3818), transcribed unchanged.
% Restated in docs/theory.md §9.4 (SMIB).
%
% Model notes (synergrid reading of the PST columns):
% - machine 1: x''_d = 0 and x_d > 0, so PST's two-axis transient model (mac_tra);
% - machine 2 is the infinite bus: classical, x'_d = 0.001 on 100 MVA, flagged
%   by ibus_con so that its speed and angle are held constant;
% - the SVC rows of appendix A (shc_con, svcm_ctrl) belong to the chapter-4
%   variant and are in smib_svc.m, not here.
% - no sw_con: the chapter-3 disturbance (fault on the first 2-3 line at 0.2 s,
%   line out at 0.27 s, reclosed at 0.36 s; docs/theory.md §9.1) needs a
%   reclosure, which PST 3.0 switching cannot express.  See docs/cases.md.

% Bus data (appendix A): bus 1 is a PV bus (V = 1.00, P = 0.9, Q guess 0.436),
% bus 2 the load/SVC bus with no load, bus 3 the swing (infinite) bus.
% number V angle Pg Qg Pl Ql G B type Qmax Qmin
bus = [ ...
1  1.00  0.00  0.9   0.436  0.00  0.00  0.00  0.00  2  99  -99;
2  1.00  0.00  0.00  0.00   0.00  0.00  0.00  0.00  3  99  -99;
3  1.00  0.00  0.00  0.00   00.0  0.00  0.00  0.00  1  99  -99];

% Lines (appendix A): transformer 1-2, x = 0.2; lines 2-3 with x = 0.93 and 0.5.
% from to r x b tap phase
line = [ ...
1  2  0.00  0.2   0.0  1  0.0;
2  3  0.00  0.93  0.0  1  0.0;
2  3  0.00  0.5   0.0  1  0.0];

% Machines (appendix A), 21 PST columns, machine base 100 MVA:
% no bus mva xl ra xd x'd x''d T'do T''do xq x'q x''q T'qo T''qo H d0 d1 bus S(1.0) S(1.2)
mac_con = [ ...
1  1  100  0.15    0.003  1.81  0.3    0.0  8.0  0.0  1.76  0.65  0.0  1.0  0.0  3.5  1  0  1  0  0;
2  3  100  0.0001  0.0    0.0   0.001  0.0  0.0  0.0  0.00  0.00  0.0  0.0  0.0  8.0  0  0  3  0  0];

% Infinite-bus flags, one per machine (appendix A): machine 2 is the infinite bus.
ibus_con = [0 1];

% Simple static exciter, type 0 (appendix A): T_R = 0, K_A = 200, T_A = 0.015 s,
% V_R within +-15.
% type mach TR KA TA TB TC VRmax VRmin KE TE E1 SE1 E2 SE2 KF TF
exc_con = [0 1 0 200 0.015 0 0 15.0 -15.0 0 0 0 0 0 0 0 0];

% Thermal turbine-governor, model 1 (appendix A): 1/R = 25, T_max = 17.5 pu.
% type mach wf 1/R Tmax Ts Tc T3 T4 T5
tg_con = [1 1 1 25.0 17.5 0.1 0.5 0.0 1.25 5.0];

% Speed-input PSS of the comparison study (appendix A; the same numbers as the
% dissertation's eq. 3.72 and Table 4.2): K = 13.775, T_w = 1.41 s, two identical
% lead-lag stages 0.154/0.033 s, output within +-0.2 pu.
% type mach K Tw T1 T2 T3 T4 Vmax Vmin
pss_con = [1 1 13.775 1.41 .154 .033 .154 .033 .2 -.2];

% Bus 2 load representation (appendix A, "dyn_load bus"): all four fractions
% zero, i.e. constant impedance (the bus carries no load in the power flow).
% bus Pconst_P Qconst_P Pconst_I Qconst_I
load_con = [2 0 0 0 0];
