# A bank doublet at cruise: +20 deg, -20 deg, level (eha_flight --scenario bank_doublet).
description: bank doublet +-20 deg at cruise, pitch held at trim
config: 737_cruise
duration_s: 12.0
bank: step:20deg@1+step:-40deg@4.5+step:20deg@8
pitch: const:0
